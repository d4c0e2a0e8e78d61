"""What every task provides: an environment, an expert, a violation oracle, and disjoint seeds.

A :class:`Task` owns one gymnasium environment. ``step`` returns the task's own reward and an
``info`` with ``cost`` (safety cost of the step), ``success`` and ``route_completion``; the
shared-control environment hides the reward from the novice (the method is reward-free) and passes
all of it on in ``infos``. ``state()`` is the snapshot the expert and the oracle read (see
:mod:`human_models.protocol`).
"""

from __future__ import annotations

import inspect
from abc import ABC, abstractmethod
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from human_models.protocol import Expert, ViolationOracle


class EpisodeOver(RuntimeError):
    """Stepping a task whose episode has terminated or been truncated, before ``reset``."""


def keyword_names(function: Any) -> tuple[set[str], bool]:
    """The keywords ``function`` names (``self`` and ``render_mode`` aside), and whether it takes ``**kwargs``."""
    params = inspect.signature(function).parameters.values()
    names = {p.name for p in params if p.kind in (p.KEYWORD_ONLY, p.POSITIONAL_OR_KEYWORD)} - {"self", "render_mode"}
    return names, any(p.kind is p.VAR_KEYWORD for p in params)


def unknown_options(task_id: str, options: dict[str, Any], known: Any) -> None:
    """Raise ValueError naming the keys of ``options`` not in ``known`` (task ``task_id``'s options)."""
    unknown = sorted(set(options) - set(known))
    if unknown:
        raise ValueError(f"task {task_id!r} takes no option {', '.join(map(repr, unknown))} (task_options."
                         f"{unknown[0]}); its options: {', '.join(sorted(known)) or 'none'}")


class Task(ABC):
    """One instance of a task. Subclasses set the class attributes and implement the hooks.

    Attributes:
        id: the task id used by :func:`pvp_hitl.make_task`.
        discrete: True for a ``Discrete`` action space.
        throttle_axis: the index of the throttle / acceleration component of a continuous action
            (None: no such axis); a simulated human with ``no_brake`` keeps it >= 0.
        action_names: the names of a discrete task's actions, by index (a device's HUD shows the novice's
            proposal by name); () = unnamed.
        observation_space, action_space: declared once per instance (the same objects on every call).
        train_seeds, test_seeds, val_seeds: disjoint episode seeds; training draws from the first,
            evaluation uses the second, model selection (the best checkpoint) the third.
        expert, oracle: the task's expert policy and violation oracle ``C(s, a)``.
        max_episode_steps: the time limit.
        render_mode: None or "rgb_array".
    """

    id: ClassVar[str]
    discrete: ClassVar[bool]
    throttle_axis: ClassVar[int | None] = None
    action_names: ClassVar[tuple[str, ...]] = ()
    train_seeds: ClassVar[range]
    test_seeds: ClassVar[range]
    val_seeds: ClassVar[range]

    observation_space: gym.Space
    action_space: gym.Space
    expert: Expert
    oracle: ViolationOracle
    max_episode_steps: int

    def __init__(self, render_mode: str | None = None) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"task {self.id!r}: render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self._done = True

    @classmethod
    def check_options(cls, options: dict[str, Any]) -> int | None:
        """Check the constructor keywords ``options`` (a run's ``[task_options]``) without building the
        task: a ValueError names an option it does not take. Returns the time limit (``max_episode_steps``)
        an instance made with them has, or None where only an instance knows it. The default reads the
        constructor's signature (any option passes a ``**kwargs`` constructor); tasks override it."""
        names, any_keyword = keyword_names(cls.__init__)
        if not any_keyword:
            unknown_options(cls.id, options, names)
        return None

    # -- the public API -------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None) -> tuple[Any, dict]:
        """Start an episode (``seed`` picks the layout / scene) and return ``(obs, info)``."""
        obs, info = self._reset(seed)
        self._done = False
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
        """Apply ``action``; ``info`` holds ``cost``, ``success`` and ``route_completion``."""
        if self._done:
            raise EpisodeOver(f"task {self.id!r}: step() called after the episode ended; call reset() first")
        return self.apply_checked(self.check_action(action))

    def apply_checked(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
        """``step`` for an action already returned by :meth:`check_action` in an episode that is not
        over (the shared-control step validates both actors' actions itself, and calls this)."""
        obs, reward, terminated, truncated, info = self._step(action)
        self._done = terminated or truncated
        return obs, reward, terminated, truncated, info

    def check_action(self, action: Any) -> Any:
        """Return ``action`` in canonical form, or raise ValueError naming what is wrong with it."""
        space = self.action_space
        if isinstance(space, gym.spaces.Discrete):
            if isinstance(action, np.ndarray):
                if action.shape != ():
                    raise ValueError(f"task {self.id!r}: action has shape {action.shape}, expected a scalar")
                action = action.item()
            if not isinstance(action, int | np.integer) or isinstance(action, bool):
                raise ValueError(f"task {self.id!r}: action {action!r} is not an integer")
            if not 0 <= action < space.n:
                raise ValueError(f"task {self.id!r}: action {action} is outside Discrete({space.n})")
            return int(action)
        arr = np.asarray(action, dtype=np.float32)
        if arr.shape == space.shape and self._within_bounds(arr, space):
            return arr  # the common case, checked without a numpy call per condition
        if arr.shape != space.shape:
            raise ValueError(f"task {self.id!r}: action has shape {arr.shape}, expected {space.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"task {self.id!r}: action {arr.tolist()} is not finite")
        if np.any(arr < space.low) or np.any(arr > space.high):
            raise ValueError(
                f"task {self.id!r}: action {arr.tolist()} is outside the space "
                f"[{space.low.tolist()}, {space.high.tolist()}]"
            )
        return arr

    def _within_bounds(self, arr: np.ndarray, space: gym.spaces.Box) -> bool:
        """True if every element of ``arr`` lies in the space's finite bounds (NaN does not)."""
        cached = getattr(self, "_bounds", None)
        if cached is None or cached[0] is not space:
            finite = bool(np.isfinite(space.low).all() and np.isfinite(space.high).all())
            cached = self._bounds = (space, space.low.ravel().tolist(), space.high.ravel().tolist(), finite)
        _, low, high, finite = cached
        return finite and all(lo <= x <= hi for x, lo, hi in zip(arr.ravel().tolist(), low, high, strict=True))

    @property
    def episode_over(self) -> bool:
        return self._done

    @abstractmethod
    def state(self) -> Any:
        """The snapshot of the current state that the expert and the oracle read."""

    def render(self) -> np.ndarray | None:
        """An RGB frame when made with ``render_mode='rgb_array'``."""
        return None

    @property
    def render_fps(self) -> int:
        """Frames per second of a rendered episode, one frame per step (the envs' ``metadata["render_fps"]``):
        the task's control rate where it has one (MetaDrive 10 Hz, highway its ``policy_frequency``), 10 else."""
        return 10

    def hud(self, state: Any) -> str:
        """One line about ``state`` for a real human's heads-up display (e.g. the speed); "" for none."""
        return ""

    def screen_pose(self, state: Any) -> tuple[float, float, float] | None:
        """Where the agent is on :meth:`render`'s frame, for a device to draw the novice's proposal there:
        ``(x, y, heading)``, x and y as fractions of the frame's width and height, heading in radians in
        screen coordinates (0 = right, pi/2 = down); None (the default) where the task cannot say."""
        return None

    def close(self) -> None:  # noqa: B027 - a no-op default, overridden where there is a simulator
        """Release the simulator."""

    # -- hooks ----------------------------------------------------------------------------------
    @abstractmethod
    def _reset(self, seed: int | None) -> tuple[Any, dict]: ...

    @abstractmethod
    def _step(self, action: Any) -> tuple[Any, float, bool, bool, dict]: ...
