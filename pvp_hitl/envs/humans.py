"""Humans from specifications: a mapping of parameters, a name, a callable, or a Human itself.

:func:`resolve_human` is what ``make_novice_env(task, human=...)`` and the trainer use;
:class:`~human_models.NoHuman` (nobody takes over) is what ``"none"`` resolves to.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, Protocol, runtime_checkable

from human_models import Decision, Human, HumanBase, HumanParams, NoHuman, make_simulated_human
from pvp_hitl.config import HumanConfig
from pvp_hitl.tasks import Task

HumanSpec = Human | HumanParams | Mapping[str, Any] | Callable[[Task], Human] | str | None
DEVICE_KINDS = ("keyboard", "gamepad")


@runtime_checkable
class MinimalHuman(Protocol):
    """The two methods a human must have; :func:`as_human` adds :class:`HumanBase`'s defaults."""

    def reset(self, *, seed: int | None = None) -> None: ...

    def act(self, observation: Any, novice_action: Any, state: Any) -> Decision: ...


class _WithDefaults(HumanBase):
    """A :class:`MinimalHuman` with the defaults of the lifecycle methods it lacks."""

    def __init__(self, human: MinimalHuman) -> None:
        self.human = human
        self.reset, self.act = human.reset, human.act


def as_human(human: Human | MinimalHuman) -> Human:
    """``human`` itself if it implements :class:`~human_models.Human`, else wrapped with the defaults."""
    if isinstance(human, Human):
        return human
    if isinstance(human, MinimalHuman):
        return _WithDefaults(human)
    raise TypeError(f"{human!r} is not a human: it needs reset(*, seed) and act(observation, novice_action, state)")


def human_from_config(cfg: HumanConfig, task: Task, seed: int | None, horizon: int | None = None) -> Human:
    """The human of a run's ``[human]`` table: a simulated human with its parameters (``horizon``: the
    run's steps, over which a fatigued one's parameters move), or a device."""
    if cfg.kind == "simulated":
        return make_simulated_human(task, seed=seed, horizon=horizon, **cfg.params().simulated_kwargs())
    return resolve_human(cfg.kind if cfg.rate is None else {"kind": cfg.kind, "fps": cfg.rate}, task)


def resolve_human(human: HumanSpec, task: Task, seed: int | None = None) -> Human:
    """Turn a human specification into a human for ``task``.

    ``human`` is a :class:`~human_models.Human`; a mapping of :class:`~human_models.SimulatedHuman`
    parameters (or ``{"kind": "keyboard", **device options}``); a callable ``task -> Human``;
    ``"simulated"`` or ``"expert"`` (a perfect simulated human); ``"none"`` / None (nobody
    intervenes); or ``"keyboard"`` / ``"gamepad"`` (a real person).
    """
    if human is None or human == "none":
        return NoHuman()
    if isinstance(human, HumanConfig):
        return human_from_config(human, task, seed)
    if isinstance(human, HumanParams):
        return make_simulated_human(task, seed=seed, **human.simulated_kwargs())
    if isinstance(human, str):
        if human in ("simulated", "expert"):
            return make_simulated_human(task, seed=seed)
        if human in DEVICE_KINDS:
            from human_models import devices  # pygame is only needed for a real human

            return devices.make_device_human(human, task)
        raise ValueError(f"unknown human {human!r}; use simulated, expert, none, keyboard or gamepad")
    if isinstance(human, Mapping):
        params = dict(human)
        kind = params.pop("kind", "simulated")
        if kind in DEVICE_KINDS:
            from human_models import devices

            return devices.make_device_human(kind, task, **params)
        if kind != "simulated":
            raise ValueError(f"unknown human kind {kind!r}; use simulated, keyboard or gamepad")
        return make_simulated_human(task, **{"seed": seed, **params})
    if isinstance(human, MinimalHuman):
        return as_human(human)
    if callable(human):
        return as_human(human(task))
    raise TypeError(f"cannot make a human out of {human!r}")


__all__ = ["DEVICE_KINDS", "HumanSpec", "MinimalHuman", "as_human", "human_from_config", "resolve_human"]
