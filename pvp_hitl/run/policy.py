"""Trained policies from run directories: :func:`load_policy` and ``pvp-hitl eval`` (docs/design.md, "Runs").

A run directory holds ``weights.pt`` (the final policy) and, when the run evaluated on validation
seeds, ``best.pt`` (the policy selected there). :func:`load_policy` rebuilds the run's learner from
its ``config.toml`` (an SB3 baseline: its ``model.zip``, :mod:`pvp_hitl.run.sb3_policy`), loads the
weights (``weights_only=True``) and returns a :class:`Policy` whose ``predict(obs)`` is the novice's
deterministic action.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from pvp_hitl.config import RunConfig
from pvp_hitl.learners.base import Learner
from pvp_hitl.learners.registry import build_learner
from pvp_hitl.learners.variants import resolve_run_config, variant
from pvp_hitl.run.verify import verified_weights, verify_run
from pvp_hitl.tasks import Task, make_task

WEIGHT_FILES = {"final": "weights.pt", "best": "best.pt"}


@dataclass
class Policy:
    """A trained novice; ``task`` is the task it was trained on. ``policy(obs)`` is its action for one
    observation; :meth:`predict` has Stable-Baselines3's signature."""

    learner: Learner
    config: RunConfig
    task: Task
    source: Path
    warnings: list[str] = field(default_factory=list)  # what could not be verified, or was allowed edited

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, None]:
        """``(actions, state)`` as SB3's ``predict``: the action for one observation, or an array of actions for
        a batch (an array with one more leading axis than the observation space's shape). The novice is
        deterministic and has no recurrent state: ``deterministic=False`` gives the same actions (as SB3's
        TD3 does) and ``state`` comes back None."""
        obs = np.asarray(observation)
        shape = tuple(self.task.observation_space.shape)
        if obs.shape == shape:
            return np.asarray(self(obs)), None
        if obs.ndim == len(shape) + 1 and obs.shape[1:] == shape:
            return np.stack([np.asarray(self(o)) for o in obs]), None
        raise ValueError(f"predict: an observation of shape {shape} or a batch of shape (n, *{shape}) expected, "
                         f"got {obs.shape}")

    def __call__(self, obs: Any) -> Any:
        return self.learner.act(obs, explore=False, step=0)


def load_weights(learner: Learner, weights: dict[str, torch.Tensor], source: Path) -> None:
    """Copy ``weights`` (a ``weights.pt``) into the learner's networks; the names must match exactly."""
    copy_weights(learner.weights(), weights, source)  # views of the parameters: copying into them sets the networks


def copy_weights(own: dict[str, torch.Tensor], weights: dict[str, torch.Tensor], source: Path) -> None:
    """Copy ``weights`` into the tensors ``own`` (same names, same shapes, else ValueError naming ``source``)."""
    if set(own) != set(weights):
        missing, extra = sorted(set(own) - set(weights)), sorted(set(weights) - set(own))
        raise ValueError(f"{source} does not hold this learner's weights (missing {missing[:3]}, "
                         f"unexpected {extra[:3]})")
    with torch.no_grad():
        for name, tensor in own.items():
            if tensor.shape != weights[name].shape:
                raise ValueError(f"{source}: {name} has shape {tuple(weights[name].shape)}, the learner "
                                 f"{tuple(tensor.shape)}")
            tensor.copy_(weights[name])


def load_policy(run_dir: str | Path, which: str = "final", *, task: Task | None = None,
                allow_edited: bool = False) -> Policy:
    """The policy of the run in ``run_dir``: ``which="final"`` (``weights.pt``) or ``"best"`` (``best.pt``).

    The weights must match their own digest and be finite; ``config.toml`` and the weights must be what
    the run's sealed ``summary.json`` (or, for a killed run, its checkpoint) recorded. A mismatch raises
    :class:`~runlog.manifest.EditedRunError` unless ``allow_edited`` (then it is in ``Policy.warnings``).
    """
    run_dir = Path(run_dir)
    if which not in WEIGHT_FILES:
        raise ValueError(f"which must be 'final' or 'best', got {which!r}")
    path = run_dir / WEIGHT_FILES[which]
    if not (run_dir / "config.toml").exists():
        raise ValueError(f"{run_dir} holds no run (no config.toml)")
    if not path.exists():
        hint = " (best.pt is written by runs that evaluate on validation seeds)" if which == "best" else \
            " (written when the run finishes)"
        raise ValueError(f"{run_dir} has no {path.name}{hint}")
    summary, checked = verify_run(run_dir, names=("config.toml",), allow_edited=allow_edited)
    weights, warnings = verified_weights(run_dir, path.name, summary, allow_edited)
    cfg = RunConfig.load(run_dir / "config.toml", saved=True)
    try:  # a registered task only: nothing is imported from the run directory's config
        task = task or make_task(cfg.task, **(cfg.task_options or {}))
    except ValueError as err:
        raise ValueError(f"{run_dir / 'config.toml'}: {err}") from None
    v = variant(cfg.algo, task.discrete)
    if v.base == "sb3":  # a Stable-Baselines3 baseline: its model.zip, with the verified weights
        from pvp_hitl.run.sb3_policy import sb3_learner

        return Policy(sb3_learner(run_dir, cfg.algo, weights, path, task.discrete), cfg, task, path,
                      checked.warnings + warnings)
    cfg = resolve_run_config(cfg, v)
    learner = build_learner(cfg, v, task.observation_space, task.action_space)
    load_weights(learner, weights, path)
    return Policy(learner, cfg, task, path, checked.warnings + warnings)
