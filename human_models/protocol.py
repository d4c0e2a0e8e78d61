"""The protocol between a task, a human and the shared-control environment.

A human knows a task only through two objects (docs/design.md, "Architecture"):

* an :class:`Expert` — the competent human's policy, ``expert(state) -> action``; a
  :class:`StochasticExpert` also gives the Gaussian it acts from, ``distribution(state) -> (mean, std)``;
* a :class:`ViolationOracle` — ``C(s, a) in {0, 1}`` for *any* action, evaluated without stepping a
  copy of the simulator, plus a way to draw a violating action for the error model.

``state`` is an opaque snapshot produced by the task (``Task.state()``) at the current step: for
MiniGrid the agent pose and door states, for highway the vehicles' kinematics. A human receives it
beside the observation and the novice's proposed action; a real person ignores it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Expert(Protocol):
    """The competent human's policy: ``expert(state) -> action``."""

    def __call__(self, state: Any) -> Any: ...


@runtime_checkable
class StochasticExpert(Expert, Protocol):
    """An :class:`Expert` whose action comes from a diagonal Gaussian (the optional part of the protocol).

    ``distribution(state)`` returns ``(mean, std)``, two arrays of the action's shape: the *unclipped*
    mean and the per-axis standard deviation (> 0) of the expert's policy at ``state``. MetaDrive's PPO
    expert is one. A simulated human draws "teacher" actions from it and evaluates the "density"
    takeover rule with it; an expert without it is deterministic, and the human declares its std.
    """

    def distribution(self, state: Any) -> tuple[np.ndarray, np.ndarray]: ...


@runtime_checkable
class ViolationOracle(Protocol):
    """The intent-violation indicator ``C(s, a)`` of the paper (appendix D)."""

    def __call__(self, state: Any, action: Any) -> bool:
        """Return True iff ``action`` violates the human's intent in ``state``."""
        ...

    def violating_action(self, state: Any, rng: np.random.Generator) -> Any | None:
        """Draw an action with ``C(state, action) = 1``, or None if every action is acceptable."""
        ...


@dataclass(frozen=True, slots=True)
class Decision:
    """A human's answer at one step: take over or not, and the action it proposes.

    The human always proposes ``action`` (``a_h``), also when it does not intervene, so that
    ``C(s, a_h)`` exists at every step (docs/design.md, "The data flow of one step").
    ``violation_novice`` is ``C(s, a_n)`` when the human evaluated it with its :attr:`Human.oracle`
    (a simulated human does), else None; the environment then asks the task's oracle itself.
    """

    intervene: bool
    action: Any
    violation_novice: bool | None = None


class StopRequested(Exception):
    """Raised by a real human's device to end the run cleanly; what was logged is kept.

    ``stopped_by`` says how (the run's ``summary.json`` records it): ``"human"`` (Esc),
    ``"window_closed"`` (the window's close button), ``"window_destroyed"`` (another client destroyed
    the window) or ``"display_lost"`` (the connection to the display server ended).
    """

    def __init__(self, message: str = "", stopped_by: str = "human") -> None:
        super().__init__(message)
        self.stopped_by = stopped_by


@runtime_checkable
class Attending(Protocol):
    """The optional part of a person's device: what it does while nobody asks it to act.

    ``idle()`` is called by the trainer between gradient steps (the window redraws at its own rate
    while the novice learns), ``idle(evaluating=True)`` before each action of an evaluation in the
    training process (the window redraws; the person's keys are not the next step's answer);
    ``episode_end(record)`` by the novice env after an episode's last step (the device shows how it
    ended). Neither may raise: a stop asked for then is raised by the next ``act``.
    """

    def idle(self, *, evaluating: bool = False) -> None: ...

    def episode_end(self, record: dict) -> None: ...


@runtime_checkable
class Interruptible(Protocol):
    """The optional part of a device that waits for a person: ``request_stop(how)`` is called from a signal
    handler (``how``: ``"SIGINT"`` or ``"SIGTERM"``); the wait in progress, or the next ``act``, ends with
    ``StopRequested(stopped_by=how)`` at the device's next poll, even where the exception the handler raises
    was swallowed on its way (a renderer's ``except Exception``). A separate protocol from
    :class:`Attending`, so that a device written before it still counts as attending.
    """

    def request_stop(self, how: str) -> None: ...


@runtime_checkable
class Human(Protocol):
    """A human sharing control with the novice.

    ``reset`` is called at the start of every episode (``seed`` re-seeds the human's randomness,
    otherwise it continues its stream); ``act`` once per step with the task observation, the
    novice's proposed action and the task's state snapshot. ``bind(task)`` is called once, when the
    human joins an environment (a real human opens its window there); ``close()`` when the
    environment closes. ``get_rng_state()`` returns a JSON-able generator state (None for a human
    without one, such as a person at a device) and ``set_rng_state`` restores it: a training
    checkpoint between episodes stores it, so that a resumed run draws what an uninterrupted one
    would. ``oracle`` is the oracle the human's ``Decision.violation_novice`` comes from (None if
    it gives none). :class:`HumanBase` supplies the defaults.
    """

    oracle: ViolationOracle | None

    def reset(self, *, seed: int | None = None) -> None: ...

    def act(self, observation: Any, novice_action: Any, state: Any) -> Decision: ...

    def bind(self, task: Any) -> None: ...

    def close(self) -> None: ...

    def get_rng_state(self) -> dict | None: ...

    def set_rng_state(self, state: dict) -> None: ...


class HumanBase:
    """Defaults of :class:`Human`'s lifecycle methods: nothing to bind or close, no random state."""

    oracle: ViolationOracle | None = None

    def bind(self, task: Any) -> None:  # noqa: B027 - a default, overridden by device humans
        """Join an environment for ``task`` (nothing to do by default)."""

    def close(self) -> None:  # noqa: B027
        """Release what the human holds (nothing by default)."""

    def get_rng_state(self) -> dict | None:
        """None: no random state to checkpoint."""
        return None

    def set_rng_state(self, state: dict) -> None:
        raise ValueError(f"{type(self).__name__} has no random state to restore")


class NoHuman(HumanBase):
    """A human who never intervenes (and proposes the novice's own action): for the RL baselines
    and for evaluating the novice alone."""

    def reset(self, *, seed: int | None = None) -> None:
        pass

    def act(self, observation: Any, novice_action: Any, state: Any) -> Decision:
        return Decision(False, novice_action)
