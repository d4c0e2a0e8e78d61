"""The keyboard human (key map in :mod:`human_models.devices`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from human_models.devices.base import APPROVE, PAUSE_KEYS, Command, DeviceHuman, pygame

DISCRETE_KEYS: dict[int, Command] = {
    pygame.K_RETURN: APPROVE, pygame.K_KP_ENTER: APPROVE, pygame.K_a: APPROVE,
    pygame.K_LEFT: 0, pygame.K_RIGHT: 1, pygame.K_UP: 2,
    pygame.K_p: 3, pygame.K_d: 4, pygame.K_t: 5, pygame.K_SPACE: 5,
}  # fmt: skip
STEER_LEFT_KEYS = frozenset({pygame.K_LEFT, pygame.K_a})
STEER_RIGHT_KEYS = frozenset({pygame.K_RIGHT, pygame.K_d})
THROTTLE_UP_KEYS = frozenset({pygame.K_UP, pygame.K_w})
THROTTLE_DOWN_KEYS = frozenset({pygame.K_DOWN, pygame.K_s})
TAKEOVER_KEYS = frozenset({pygame.K_SPACE, pygame.K_LSHIFT, pygame.K_RSHIFT})


class KeyboardHuman(DeviceHuman):
    """A person at the keyboard (key map in the module docstring).

    Args:
        task: bind to this task now (else ``bind`` or ``make_novice_env`` does it).
        fps: continuous tasks: steps per second ``act`` paces the loop to; None = no pacing.
        increment: continuous tasks: how far a held key moves its axis per step (ramping).
        steering_index: which action component is steering (the other is acceleration).
        allow_headless: accept pygame's dummy/offscreen driver (tests); otherwise that is an error.
    """

    kind = "keyboard"

    def __init__(self, task: Any = None, *, fps: float | None = 10.0, increment: float = 0.25,
                 steering_index: int = 0, allow_headless: bool = False) -> None:
        if not 0 < increment <= 2:
            raise ValueError(f"increment must be in (0, 2], got {increment!r}")
        self.increment = float(increment)
        self._held: set[int] = set()
        super().__init__(task, fps=fps, steering_index=steering_index, allow_headless=allow_headless)

    def _pause_keys(self) -> frozenset[int]:
        return PAUSE_KEYS if self._discrete else PAUSE_KEYS | {pygame.K_p}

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
            return ("Enter/A approve  Left/Right turn  Up fwd  T/Space toggle  P pickup  D drop  "
                    "F1 pause  Esc stop")
        return "arrows/WASD drive  hold Space/Shift take over  P/F1 pause  Esc stop"
