"""The gamepad human (mapping in :mod:`human_models.devices`)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from human_models.devices.base import APPROVE, PAUSE, RATE, Command, DeviceHuman, check_display, pygame

# gamepad inputs, as ("button", index) or ("dir", "left" | "right" | "up") -> discrete command
GAMEPAD_DISCRETE: dict[tuple[str, Any], Command] = {
    ("button", 0): APPROVE, ("button", 1): 4, ("button", 2): 5, ("button", 3): 3,
    ("dir", "left"): 0, ("dir", "right"): 1, ("dir", "up"): 2,
}  # fmt: skip


class GamepadHuman(DeviceHuman):
    """A person with a gamepad (mapping in the module docstring).

    Raises RuntimeError at construction when no joystick is connected.

    Args:
        task: bind to this task now (else ``bind`` or ``make_novice_env`` does it).
        fps: continuous tasks: steps per second ``act`` paces the loop to (default 5); None = no pacing.
        index: which connected joystick to use.
        steer_axis, throttle_axis: stick axes; the throttle axis is inverted (pushed up = +).
        dead_zone: stick values below this magnitude count as 0 (the rest is rescaled to [0, 1]).
        takeover_buttons: buttons that, held, mean "I take over" (continuous tasks).
        pause_button: the button that pauses and resumes.
        button_map: discrete tasks: ("button", i) / ("dir", "left"|"right"|"up") -> action or "approve".
        joystick: use this joystick object (get_axis / get_button / get_hat / get_num*) instead.
        steering_index: which action component is steering (the other is acceleration).
        countdown, end_hold: seconds of "get ready" before a continuous episode, of its last frame after any.
        allow_headless: accept pygame's dummy/offscreen driver (tests); otherwise that is an error.
    """

    kind = "gamepad"

    def __init__(self, task: Any = None, *, fps: float | None = RATE, index: int = 0, steer_axis: int = 0,
                 throttle_axis: int = 1, dead_zone: float = 0.1, takeover_buttons: Sequence[int] = (0, 5),
                 pause_button: int = 7, button_map: Mapping[tuple[str, Any], Command] | None = None,
                 joystick: Any = None, steering_index: int = 0, countdown: float = 2.0, end_hold: float = 1.0,
                 allow_headless: bool = False) -> None:
        check_display(self.kind, allow_headless)  # before looking for a joystick
        if not 0 <= dead_zone < 1:
            raise ValueError(f"dead_zone must be in [0, 1), got {dead_zone!r}")
        if joystick is None:
            pygame.joystick.init()
            count = pygame.joystick.get_count()
            if count == 0:
                raise RuntimeError("no gamepad/joystick found: connect one (and check that SDL sees it, "
                                   "e.g. in /dev/input/), or use the keyboard human instead")
            if not 0 <= index < count:
                raise RuntimeError(f"gamepad index {index} out of range: {count} joystick(s) found")
            joystick = pygame.joystick.Joystick(index)
            joystick.init()
        self.joystick = joystick
        self.steer_axis, self.throttle_axis, self.dead_zone = steer_axis, throttle_axis, float(dead_zone)
        self.takeover_buttons = tuple(takeover_buttons)
        self.pause_button = pause_button
        self.button_map = dict(GAMEPAD_DISCRETE if button_map is None else button_map)
        self._prev: set[tuple[str, Any]] = set()
        super().__init__(task, fps=fps, steering_index=steering_index, countdown=countdown, end_hold=end_hold,
                         allow_headless=allow_headless)

    def _axis(self, i: int) -> float:
        js = self.joystick
        v = float(js.get_axis(i)) if i < js.get_numaxes() else 0.0
        if abs(v) <= self.dead_zone:
            return 0.0
        return float(np.sign(v) * (abs(v) - self.dead_zone) / (1.0 - self.dead_zone))

    def _pressed(self) -> set[tuple[str, Any]]:
        """The inputs held now: buttons, and the D-pad / left stick as directions."""
        js = self.joystick
        pressed = {("button", b) for b in range(js.get_numbuttons()) if js.get_button(b)}
        hx, hy = js.get_hat(0) if js.get_numhats() else (0, 0)
        x, y = self._axis(self.steer_axis), -self._axis(self.throttle_axis)
        if hx < 0 or x < -0.6:
            pressed.add(("dir", "left"))
        if hx > 0 or x > 0.6:
            pressed.add(("dir", "right"))
        if hy > 0 or y > 0.6:
            pressed.add(("dir", "up"))
        return pressed

    def _poll_device(self) -> list[Command]:
        now = self._pressed()
        new, self._prev = now - self._prev, now
        commands: list[Command] = [PAUSE] if ("button", self.pause_button) in new else []
        if self._discrete:
            commands += [self.button_map[i] for i in sorted(new, key=str) if i in self.button_map]
        return commands

    def _continuous_action(self) -> np.ndarray:
        return np.array([self._axis(self.steer_axis), -self._axis(self.throttle_axis)])

    def _taking_over(self) -> bool:
        js = self.joystick
        return any(b < js.get_numbuttons() and js.get_button(b) for b in self.takeover_buttons)

    def _help(self) -> str:
        if self._discrete:
            return "D-pad turn/forward   A approve   X toggle   Y pickup   B drop   Start pause"
        return "left stick drive   HOLD A or RB to take over   Start pause"
