"""The simulated human's flags of ``train`` and ``rollout``, generated from
:data:`~human_models.params.PARAMS` (docs/design.md, "The human model")."""

from __future__ import annotations

import argparse

from human_models.params import PARAMS

HUMAN_FLAGS = [(spec.name, f"human.{spec.name}") for spec in PARAMS]


def add_human_flags(p: argparse.ArgumentParser) -> None:
    """The simulated human's flags, generated from :data:`~human_models.params.PARAMS`: one per
    :class:`~human_models.params.HumanParams` field (default: the config's, else the field's default)."""
    g = p.add_argument_group("simulated human (docs/design.md, \"The human model\")")
    for spec in PARAMS:
        g.add_argument(spec.flag, **spec.flag_kwargs())


def human_from_flags(args: argparse.Namespace) -> dict:
    """The human parameters given as flags."""
    return {name: getattr(args, name) for name, _ in HUMAN_FLAGS if getattr(args, name) is not None}
