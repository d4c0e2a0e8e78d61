"""A device's time between the questions: the holds (countdown, episode end), pause, and the redraws while the
novice learns or is evaluated (``Attending.idle``).

Between two ``act`` calls the window keeps redrawing at up to :data:`IDLE_HZ`:

- while the novice **learns** (the trainer calls ``idle()`` after each gradient step) the events are
  pumped but stay in the queue: a key pressed then is the next step's answer;
- while the novice is **evaluated** in the training process (``eval.workers = 0``; the trainer calls
  ``idle(evaluating=True)`` before each of the evaluation's actions) the keys are read and dropped, so
  none becomes an action of the next step; the banner says EVALUATING. Esc and the close button are
  *held*: the evaluation finishes (its rows are kept) and the next ``act`` stops the run as they do
  there; F1 is held too and pauses at the next ``act``. A lost display or window stops at once.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from typing import Any

from human_models.devices.commands import PAUSE, STOP, Command
from human_models.devices.display import pygame
from human_models.protocol import StopRequested

POLL_HZ = 60  # input polling while a wait blocks (a discrete act, pause, holds)
IDLE_HZ = 30  # the window's redraw rate between act() calls (:meth:`DevicePacing.idle`)
ACT, LEARNING, EVALUATING = "act", "learning", "evaluating"  # what the window shows: DevicePacing.phase


class DevicePacing:
    """The waits of :class:`~human_models.devices.base.DeviceHuman` (a mixin: it uses the window, the input of
    :class:`~.commands.DeviceInput` and the drawing of :class:`~.hud.DeviceHud`)."""

    task: Any
    window: Any
    countdown: float
    end_hold: float
    _stop: str | None
    _banner: str | None
    _paused: bool
    _pause_at_end: bool
    _commands: Callable[[], Iterator[Command]]
    _stop_now: Callable[[str], None]
    _check_window: Callable[[], None]
    _grab_frame: Callable[[], None]
    _draw: Callable[[], None]

    def _init_pacing(self) -> None:
        self.phase = ACT  # ACT, LEARNING or EVALUATING: set by act() and idle()
        self.evaluation_steps = 0  # the actions of the evaluation since the last act (the HUD shows them)
        self._deferred: str | None = None  # "human" / "window_closed" (a stop) or PAUSE, seen in an evaluation

    # -- the optional hooks (human_models.protocol.Attending): they never raise ------------------
    def idle(self, *, evaluating: bool = False) -> None:
        """Redraw (at most :data:`IDLE_HZ`) between steps: while the novice learns (keys wait for the next act) or,
        with ``evaluating``, while it is evaluated here (keys dropped, Esc / close / F1 held: module docstring)."""
        if self.task is None or self._stop is not None or not self.window.is_open:
            return
        phase = EVALUATING if evaluating else LEARNING
        self.evaluation_steps += evaluating
        times = self.window.frame_times
        if times and time.perf_counter() - times[-1] < 1.0 / IDLE_HZ:
            return
        try:
            if self.phase == ACT:  # the state the next act() is about
                self._grab_frame()
            self.phase = phase
            if evaluating:
                self._drop_input()
            else:
                pygame.event.pump()
            self._draw()
            self._check_window()
        except StopRequested as stop:
            self._stop = stop.stopped_by

    def episode_end(self, record: dict) -> None:
        """Show the episode's last frame and how it ended for ``end_hold`` s; then wait if F2 asked to."""
        if self.task is None or self._stop is not None:
            return
        outcome = "SUCCESS" if record.get("success") else "CRASH" if record.get("cost", 0) > 0 else \
            "TIME UP" if record.get("truncated") else "EPISODE OVER"
        try:
            self._grab_frame()
            if self.end_hold > 0:
                self._hold(self.end_hold, lambda _left: outcome)
            if self._pause_at_end:
                self._pause_at_end = False
                self._banner = f"{outcome} - paused"
                self._pause()
        except StopRequested as stop:
            self._stop = stop.stopped_by
        finally:
            self._banner = None

    # -- the waits ------------------------------------------------------------------------------
    def _drop_input(self) -> None:
        """Read the pending input and drop it, holding a stop (Esc, the close button) or a pause for the next act."""
        try:
            for command in self._commands():
                if command == STOP:
                    self._deferred = "human"
                elif command == PAUSE and self._deferred is None:
                    self._deferred = PAUSE
        except StopRequested as stop:
            if stop.stopped_by != "window_closed":
                raise
            self._deferred = "window_closed"

    def _take_deferred(self) -> str | None:
        """What an evaluation held for this act (a ``stopped_by`` or PAUSE), forgotten once taken."""
        held, self._deferred = self._deferred, None
        return held

    def _hold(self, seconds: float, banner: Callable[[float], str]) -> None:
        """Show ``banner(seconds_left)`` for ``seconds``, handling Esc and pause meanwhile."""
        end = time.monotonic() + seconds
        try:
            while (left := end - time.monotonic()) > 0:
                self._banner = banner(left)
                self._draw()
                for command in self._commands():
                    if command == STOP:
                        self._stop_now("human")
                    if command == PAUSE:
                        self._pause()
                self.window.clock.tick(POLL_HZ)
        finally:
            self._banner = None

    def _pause(self) -> None:
        """Block until the pause key is pressed again; Esc still stops."""
        self._paused = True
        try:
            while True:
                self._draw()
                for command in self._commands():
                    if command == STOP:
                        self._stop_now("human")
                    if command == PAUSE:
                        return
                self.window.clock.tick(POLL_HZ)
        finally:
            self._paused = False

    def _countdown(self) -> None:
        """The "get ready" hold before a continuous episode's first step."""
        self._hold(self.countdown, lambda left: f"get ready  {math.ceil(left)}")


__all__ = ["ACT", "EVALUATING", "IDLE_HZ", "LEARNING", "POLL_HZ", "DevicePacing"]
