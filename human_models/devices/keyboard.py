"""The keyboard human (key map in :mod:`human_models.devices`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from human_models.devices.base import APPROVE, RATE, Command, DeviceHuman, pygame

# One key map for every task: a key means one thing, or nothing, on each (the module docstring's table).
DISCRETE_KEYS: dict[int, Command] = {
    pygame.K_RETURN: APPROVE, pygame.K_KP_ENTER: APPROVE,
    pygame.K_LEFT: 0, pygame.K_RIGHT: 1, pygame.K_UP: 2,
    pygame.K_p: 3, pygame.K_d: 4, pygame.K_t: 5,
}  # fmt: skip
STEER_LEFT_KEYS = frozenset({pygame.K_LEFT})
STEER_RIGHT_KEYS = frozenset({pygame.K_RIGHT})
THROTTLE_UP_KEYS = frozenset({pygame.K_UP})
THROTTLE_DOWN_KEYS = frozenset({pygame.K_DOWN})
TAKEOVER_KEYS = frozenset({pygame.K_SPACE, pygame.K_LSHIFT, pygame.K_RSHIFT})


class KeyboardHuman(DeviceHuman):
    """A person at the keyboard (key map in the module docstring).

    Args:
        task: bind to this task now (else ``bind`` or ``make_novice_env`` does it).
        fps: continuous tasks: steps per second ``act`` paces the loop to (default 5); None = no pacing.
        increment: continuous tasks: how far a held key moves its axis per step (ramping).
        steering_index: which action component is steering (the other is acceleration).
        countdown, end_hold: seconds of "get ready" before a continuous episode, of its last frame after any.
        allow_headless: accept pygame's dummy/offscreen driver (tests); otherwise that is an error.
    """

    kind = "keyboard"

    def __init__(self, task: Any = None, *, fps: float | None = RATE, increment: float = 0.25,
                 steering_index: int = 0, countdown: float = 2.0, end_hold: float = 1.0,
                 allow_headless: bool = False) -> None:
        if not 0 < increment <= 2:
            raise ValueError(f"increment must be in (0, 2], got {increment!r}")
        self.increment = float(increment)
        self._held: set[int] = set()
        super().__init__(task, fps=fps, steering_index=steering_index, countdown=countdown, end_hold=end_hold,
                         allow_headless=allow_headless)

    def _on_event(self, event: Any) -> Command | None:
        key = getattr(event, "key", None)
        if event.type == pygame.KEYDOWN:
            self._held.add(key)
            return DISCRETE_KEYS.get(key) if self._discrete else None
        if event.type == pygame.KEYUP:
            self._held.discard(key)
        elif event.type == pygame.WINDOWFOCUSLOST:
            self._held.clear()  # key releases outside the window are never seen
        return None

    def _continuous_action(self) -> np.ndarray:
        held = self._held
        target = np.array([
            bool(held & STEER_RIGHT_KEYS) - bool(held & STEER_LEFT_KEYS),
            bool(held & THROTTLE_UP_KEYS) - bool(held & THROTTLE_DOWN_KEYS),
        ], dtype=float)  # fmt: skip
        return self._current + np.clip(target - self._current, -self.increment, self.increment)

    def _taking_over(self) -> bool:
        return bool(self._held & TAKEOVER_KEYS)

    def _help(self) -> str:
        if self._discrete:
            return "Enter approve   Left/Right turn   Up forward   P pickup   D drop   T toggle"
        return "arrows steer/throttle   HOLD Space or Shift to take over"
