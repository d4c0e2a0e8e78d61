"""What a device's window shows: the task's frame, the novice's proposal drawn on it, the banner and the HUD lines."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from human_models.devices.display import pygame
from human_models.devices.pacing import EVALUATING, LEARNING
from human_models.devices.window import NOVICE, PERSON, arrow
from human_models.protocol import StopRequested


class DeviceHud:
    """The drawing of :class:`~human_models.devices.base.DeviceHuman` (a mixin: it reads the device's state)."""

    kind: str
    task: Any
    window: Any
    phase: str
    evaluation_steps: int
    episode: int
    steps: int
    _discrete: bool
    _paused: bool
    _pause_at_end: bool
    _intervening: bool
    _banner: str | None
    _deferred: str | None
    _state: Any
    _state_line: str
    _novice_action: Any
    _current: np.ndarray
    _ep_steps: int
    _ep_takeovers: int
    _from_space: Any
    takeover_rate: float

    def _title(self) -> str:
        return f"pvp-hitl: {self.kind} human - {getattr(self.task, 'id', 'task')}"

    def _grab_frame(self) -> None:
        try:
            frame = self.task.render()
        except StopRequested:  # a signal during the render: the stop is not a rendering failure
            raise
        except Exception:  # a task without rgb rendering may raise instead of returning None
            frame = None
        self.window.caption(self._title())  # a simulator's own viewer may rename the window
        self.window.set_frame(frame)

    def _draw(self) -> None:
        lit = self._paused or (self._intervening and not self._discrete) or self._deferred is not None
        hud = [(line, i == 1 and lit) for i, line in enumerate(self._hud_lines())]
        banner = self._banner or ("PAUSED" if self._paused else "EVALUATING" if self.phase == EVALUATING else None)
        self.window.draw(hud, banner=banner, overlay=self._overlay)

    def _overlay(self, screen: Any, rect: tuple[int, int, int, int]) -> None:
        """The novice's proposal drawn where the agent is: an arrow on the grid, a ghost of steering and throttle
        on the road (with the person's own in yellow while they drive)."""
        pose = getattr(self.task, "screen_pose", lambda _s: None)(self._state) if self._state is not None else None
        if pose is None or self._novice_action is None or self.phase in (LEARNING, EVALUATING):
            return
        x, y, w, h = rect
        at, heading, cell = (x + pose[0] * w, y + pose[1] * h), pose[2], min(w, h) / 8
        if self._discrete:
            a = int(self._novice_action)
            turns = {0: -math.pi / 2, 1: math.pi / 2, 2: 0.0}
            if a in turns:
                arrow(screen, NOVICE, at, heading + turns[a], cell * 0.9)
            else:
                pygame.draw.circle(screen, NOVICE, at, cell * 0.45, 3)
            return
        for value, color in ((self._from_space(self._novice_action), NOVICE), (self._current, PERSON)):
            if color is PERSON and not self._intervening:
                continue
            length = cell * (1.2 + 0.8 * float(value[1]))  # longer = more throttle
            arrow(screen, color, at, heading + 0.6 * float(value[0]), max(length, cell * 0.3), 3)

    def _hud_lines(self) -> list[str]:
        ep_rate = self._ep_takeovers / self._ep_steps if self._ep_steps else 0.0
        lines = [f"episode {self.episode}: {self._ep_steps} steps, takeover {ep_rate:.0%}   "
                 f"all: {self.steps} steps, takeover {self.takeover_rate:.0%}   {self._state_line}"]
        lines.append(self._phase_line())
        lines.append(self._help() + "   F1/Pause pause   F2 pause at episode end" +
                     (" (on)" if self._pause_at_end else "") + "   Esc stop")
        if self.window.frame is None:
            lines.append("(no rgb rendering: the task was not made with render_mode='rgb_array')")
        return lines

    def _phase_line(self) -> str:
        """The HUD's second line: what the run is doing now and what a key does."""
        if self._paused:
            return "PAUSED - F1/Pause resumes, Esc stops"
        if self.phase == EVALUATING:
            held = {"human": "Esc: the run stops", "window_closed": "window closed: the run stops",
                    "pause": "F1: the run pauses"}.get(self._deferred or "", "keys are not taken: Esc stops the run")
            return f"evaluating the novice alone ({self.evaluation_steps} steps)   {held} after it"
        if self.phase == LEARNING:
            return "the novice is learning ..."
        if self._discrete:
            a = None if self._novice_action is None else int(self._novice_action)
            names = tuple(getattr(self.task, "action_names", ()))  # Task.action_names: () = unnamed
            proposal = "-" if a is None else f"{names[a]} ({a})" if 0 <= a < len(names) else str(a)
            return f"novice proposes: {proposal} (blue)   - waiting for you"
        novice = np.asarray([] if self._novice_action is None else self._novice_action, dtype=float)
        novice_text = " ".join(f"{v:+.2f}" for v in novice.ravel()) or "-"
        mode = "YOU DRIVE (yellow)" if self._intervening else "novice drives (blue)"
        return (f"{mode}   you: steer {self._current[0]:+.2f} throttle {self._current[1]:+.2f}"
                f"   novice: [{novice_text}]")

    def _help(self) -> str:
        return ""


__all__ = ["DeviceHud"]
