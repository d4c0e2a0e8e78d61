"""The device human: the protocol's methods and the two act modes, on the window (:mod:`.window`), the input
(:mod:`.commands`), the waits and redraws between questions (:mod:`.pacing`) and the HUD (:mod:`.hud`).

pygame is imported by this package only; see :mod:`human_models.devices` for the key map and the pacing.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np

from human_models.devices.commands import (
    APPROVE,
    PAUSE,
    PAUSE_AT_END,
    PAUSE_AT_END_KEYS,
    PAUSE_KEYS,
    STOP,
    Command,
    DeviceInput,
)
from human_models.devices.display import check_display, pygame
from human_models.devices.hud import DeviceHud
from human_models.devices.pacing import ACT, IDLE_HZ, POLL_HZ, DevicePacing
from human_models.devices.window import DeviceWindow
from human_models.protocol import Decision, HumanBase

RATE = 5.0  # continuous tasks: steps per second by default (module docstring, "Pacing")


class DeviceHuman(DeviceInput, DevicePacing, DeviceHud, HumanBase):
    """The window, HUD, pause, stops and pacing shared by the devices; subclasses read their input.

    Raises RuntimeError at construction when pygame has no real display (its dummy or offscreen
    driver), unless ``allow_headless=True`` (tests, scripted input), and when the window, once open,
    is not mapped or sends no event (:class:`~human_models.devices.window.DeviceWindow`).

    Args (beside the subclasses' own):
        fps: continuous tasks: steps per second ``act`` paces the loop to (default 5); None = no pacing.
        countdown: continuous tasks: seconds of "get ready" before an episode's first step (0 = none).
        end_hold: seconds an episode's last frame stays up, with how it ended (0 = none).
    """

    kind = "device"

    def __init__(self, task: Any = None, *, fps: float | None = RATE, steering_index: int = 0,
                 countdown: float = 2.0, end_hold: float = 1.0, allow_headless: bool = False) -> None:
        check_display(self.kind, allow_headless)
        self.allow_headless = bool(allow_headless)
        if fps is not None and not fps > 0:
            raise ValueError(f"fps must be > 0 or None, got {fps!r}")
        if steering_index not in (0, 1):
            raise ValueError(f"steering_index must be 0 or 1, got {steering_index!r}")
        for name, value in (("countdown", countdown), ("end_hold", end_hold)):
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be >= 0 seconds, got {value!r}")
        self.fps, self.steering_index = fps, steering_index
        self.countdown, self.end_hold = float(countdown), float(end_hold)
        self.task: Any = None
        self.window = DeviceWindow(self.kind)
        self._discrete = True
        self._paused = False
        self._pause_at_end = False
        self._stop: str | None = None  # a stop asked for where act() is not running: raised by the next act()
        self._novice_action: Any = None
        self._state: Any = None
        self._state_line = ""
        self._banner: str | None = None
        self._init_pacing()
        self._current = np.zeros(2)  # continuous: the device's action in [-1, 1]^2 (steering, throttle)
        self._intervening = False
        self.episode, self.steps, self.takeovers = 0, 0, 0
        self._ep_steps, self._ep_takeovers = 0, 0
        if task is not None:
            self.bind(task)

    # -- the Human protocol ---------------------------------------------------------------------
    def bind(self, task: Any) -> None:
        """Attach to ``task`` (discrete or continuous key map) and open the window. Idempotent."""
        space = task.action_space
        if isinstance(space, gym.spaces.Discrete):
            self._discrete = True
        elif isinstance(space, gym.spaces.Box) and space.shape == (2,) and space.is_bounded():
            self._discrete = False
        else:
            raise ValueError(f"{self.kind} human: unsupported action space {space} (need Discrete or a "
                             "bounded Box of shape (2,) = [steering, acceleration])")
        self.task = task
        self._start(verify=True)

    def reset(self, *, seed: int | None = None) -> None:
        """Start an episode (``seed`` is ignored: a person has no random stream to re-seed)."""
        self.episode += 1
        self._ep_steps = self._ep_takeovers = 0
        self._current = np.zeros(2)
        self._intervening = False

    def act(self, observation: Any, novice_action: Any, state: Any) -> Decision:
        """Ask the person: blocks for discrete tasks, returns at once (paced to ``fps``) otherwise."""
        if self.task is None:
            raise RuntimeError(f"{self.kind} human: call bind(task) first (make_novice_env does it)")
        self._raise_if_stopped()
        held = self._take_deferred()  # what the person pressed during an evaluation: stop or pause now
        if held not in (None, PAUSE):
            self._stop_now(held)
        self._start()
        self._novice_action, self._state, self.phase, self.evaluation_steps = novice_action, state, ACT, 0
        self._state_line = self.task.hud(state)
        self._grab_frame()
        if held == PAUSE:
            self._pause()
        if self._ep_steps == 0 and not self._discrete and self.countdown > 0:
            self._countdown()
        decision = self._act_discrete(novice_action) if self._discrete else self._act_continuous()
        self._intervening = decision.intervene
        self.steps += 1
        self._ep_steps += 1
        self.takeovers += decision.intervene
        self._ep_takeovers += decision.intervene
        return decision

    # -- the optional hooks (human_models.protocol.Attending): idle and episode_end in DevicePacing ----------
    def request_stop(self, how: str) -> None:
        """End the wait in progress (or the next ``act``) with ``StopRequested(stopped_by=how)`` at the next poll
        (``Interruptible.request_stop``: a signal handler calls it; an attribute write, safe there)."""
        self._stop = how

    def close(self) -> None:
        """Close the window."""
        self.window.close()

    @property
    def takeover_rate(self) -> float:
        """Fraction of the steps so far (all episodes) with ``intervene=True``; 0 before any step."""
        return self.takeovers / self.steps if self.steps else 0.0

    @property
    def frame_available(self) -> bool:
        """Whether the last ``task.render()`` gave an RGB frame (else the window shows a placeholder)."""
        return self.window.frame is not None

    # -- the two modes --------------------------------------------------------------------------
    def _act_discrete(self, novice_action: Any) -> Decision:
        n = self.task.action_space.n
        while True:  # blocks until the person answers; polls at ~60 Hz
            self._draw()
            choice = self._handle()
            if choice == APPROVE:
                return Decision(False, int(novice_action))
            if isinstance(choice, int) and 0 <= choice < n:
                return Decision(True, choice)
            self.window.clock.tick(POLL_HZ)

    def _act_continuous(self) -> Decision:
        self._handle()
        self._current = np.clip(self._continuous_action(), -1.0, 1.0)
        self._intervening = self._taking_over()
        self._draw()
        if self.fps is not None:
            self.window.clock.tick(self.fps)
        return Decision(self._intervening, self._to_space(self._current))

    def _to_space(self, value: np.ndarray) -> np.ndarray:
        """Map (steering, throttle) in [-1, 1]^2 to the task's Box."""
        space = self.task.action_space
        ordered = value if self.steering_index == 0 else value[::-1]
        out = space.low + (ordered + 1.0) / 2.0 * (space.high - space.low)
        return np.clip(out, space.low, space.high).astype(space.dtype)

    def _from_space(self, action: Any) -> np.ndarray:
        """The inverse of :meth:`_to_space`: a task action as (steering, throttle) in [-1, 1]^2."""
        space = self.task.action_space
        value = 2.0 * (np.asarray(action, dtype=float) - space.low) / (space.high - space.low) - 1.0
        return value if self.steering_index == 0 else value[::-1]

    def _continuous_action(self) -> np.ndarray:
        raise NotImplementedError

    def _taking_over(self) -> bool:
        raise NotImplementedError

    # -- window ---------------------------------------------------------------------------------
    def _start(self, verify: bool = False) -> None:
        """Open the window (verified when first opened), or reopen it if a simulator shut pygame down."""
        self.window.open(self._title(), verify=verify)
        self._check_window()


__all__ = ["APPROVE", "IDLE_HZ", "PAUSE", "PAUSE_AT_END", "PAUSE_AT_END_KEYS", "PAUSE_KEYS", "RATE", "STOP", "Command",
           "DeviceHuman", "check_display", "pygame"]
