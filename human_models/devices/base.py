"""The part every device shares: the window, pause, the stops, pacing, the two act modes.

pygame is imported here (and by the device modules) only; see :mod:`human_models.devices` for the
key map and the pacing.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from typing import Any

import gymnasium as gym
import numpy as np

from human_models.devices import x11
from human_models.devices.display import check_display, pygame
from human_models.devices.window import NOVICE, PERSON, DeviceWindow, arrow
from human_models.protocol import Decision, HumanBase, StopRequested

APPROVE, PAUSE, PAUSE_AT_END, STOP = "approve", "pause", "pause_at_end", "stop"
Command = int | str  # an action index (a discrete take-over), APPROVE, PAUSE, PAUSE_AT_END or STOP

#: keys no task uses for an action: the same on every task
PAUSE_KEYS = frozenset({pygame.K_F1, pygame.K_PAUSE})
PAUSE_AT_END_KEYS = frozenset({pygame.K_F2})

_POLL_HZ = 60
IDLE_HZ = 30  # the window's redraw rate while the novice learns (:meth:`DeviceHuman.idle`)
RATE = 5.0  # continuous tasks: steps per second by default (module docstring, "Pacing")
_STOP_MESSAGES = {"human": "pressed Esc", "window_closed": "closed the window",
                  x11.WINDOW_DESTROYED: "lost its window (destroyed by another client)",
                  x11.DISPLAY_LOST: "lost the display (the connection to the display server ended)",
                  "SIGINT": "stopped by SIGINT", "SIGTERM": "stopped by SIGTERM"}


class DeviceHuman(HumanBase):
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
        self._learning = False  # idle() since the last act(): the novice is learning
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
        self._start()
        self._novice_action, self._state, self._learning = novice_action, state, False
        self._state_line = self.task.hud(state)
        self._grab_frame()
        if self._ep_steps == 0 and not self._discrete and self.countdown > 0:
            self._hold(self.countdown, lambda left: f"get ready  {math.ceil(left)}")
        decision = self._act_discrete(novice_action) if self._discrete else self._act_continuous()
        self._intervening = decision.intervene
        self.steps += 1
        self._ep_steps += 1
        self.takeovers += decision.intervene
        self._ep_takeovers += decision.intervene
        return decision

    # -- the optional hooks (human_models.protocol.Attending): they never raise ------------------
    def idle(self) -> None:
        """Redraw (at most :data:`IDLE_HZ`) while the novice learns between steps; input waits for act()."""
        if self.task is None or self._stop is not None or not self.window.is_open:
            return
        times = self.window.frame_times
        if times and time.perf_counter() - times[-1] < 1.0 / IDLE_HZ:
            return
        try:
            if not self._learning:  # the state the next act() is about
                self._learning = True
                self._grab_frame()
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

    def request_stop(self, how: str) -> None:
        """End the wait in progress (or the next ``act``) with ``StopRequested(stopped_by=how)`` at the next poll
        (``Attending.request_stop``: a signal handler calls it; an attribute write, safe there)."""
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
            self.window.clock.tick(_POLL_HZ)

    def _act_continuous(self) -> Decision:
        self._handle()
        self._current = np.clip(self._continuous_action(), -1.0, 1.0)
        self._intervening = self._taking_over()
        self._draw()
        if self.fps is not None:
            self.window.clock.tick(self.fps)
        return Decision(self._intervening, self._to_space(self._current))

    def _hold(self, seconds: float, banner: Any) -> None:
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
                self.window.clock.tick(_POLL_HZ)
        finally:
            self._banner = None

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

    # -- input ----------------------------------------------------------------------------------
    def _commands(self) -> Iterator[Command]:
        """Commands from the pending events (one event at a time), then from polling the device; a stop
        requested meanwhile (``request_stop``) raises first, so every wait ends at its next poll."""
        self._raise_if_stopped()
        while (event := pygame.event.poll()).type != pygame.NOEVENT:
            key = getattr(event, "key", None) if event.type == pygame.KEYDOWN else None
            if event.type == pygame.QUIT or getattr(event, "type", None) == getattr(pygame, "WINDOWCLOSE", -1):
                self._stop_now("window_closed")
            elif key == pygame.K_ESCAPE:
                yield STOP
            elif key in PAUSE_KEYS:
                yield PAUSE
            elif key in PAUSE_AT_END_KEYS:
                self._pause_at_end = not self._pause_at_end
            else:
                command = self._on_event(event)
                if command is not None:
                    yield command
        self._check_window()
        yield from self._poll_device()

    def _handle(self) -> Command | None:
        """Process the pending input (pausing if asked); return the first discrete choice, if any."""
        for command in self._commands():
            if command == STOP:
                self._stop_now("human")
            if command == PAUSE:
                self._pause()
            elif self._discrete:
                return command
        return None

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
                self.window.clock.tick(_POLL_HZ)
        finally:
            self._paused = False

    def _stop_now(self, how: str) -> None:
        raise StopRequested(f"{self.kind} human {_STOP_MESSAGES[how]}", stopped_by=how)

    def _raise_if_stopped(self) -> None:
        if self._stop is not None:
            how, self._stop = self._stop, None
            self._stop_now(how)

    def _check_window(self) -> None:
        """StopRequested if the display or the window was lost (:mod:`~human_models.devices.x11`)."""
        if x11.lost() is not None and self.window.watched:
            self._stop_now(x11.lost())

    def _on_event(self, event: Any) -> Command | None:
        """A subclass hook: handle one pygame event, maybe returning a command."""
        return None

    def _poll_device(self) -> list[Command]:
        """A subclass hook: commands from polling the device's state."""
        return []

    def _continuous_action(self) -> np.ndarray:
        raise NotImplementedError

    def _taking_over(self) -> bool:
        raise NotImplementedError

    # -- window ---------------------------------------------------------------------------------
    def _start(self, verify: bool = False) -> None:
        """Open the window (verified when first opened), or reopen it if a simulator shut pygame down."""
        self.window.open(self._title(), verify=verify)
        self._check_window()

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
        lit = self._paused or (self._intervening and not self._discrete)
        hud = [(line, i == 1 and lit) for i, line in enumerate(self._hud_lines())]
        self.window.draw(hud, banner="PAUSED" if self._paused and not self._banner else self._banner,
                         overlay=self._overlay)

    def _overlay(self, screen: Any, rect: tuple[int, int, int, int]) -> None:
        """The novice's proposal drawn where the agent is: an arrow on the grid, a ghost of steering and throttle
        on the road (with the person's own in yellow while they drive)."""
        pose = getattr(self.task, "screen_pose", lambda _s: None)(self._state) if self._state is not None else None
        if pose is None or self._novice_action is None or self._learning:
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
        if self._paused:
            lines.append("PAUSED - F1/Pause resumes, Esc stops")
        elif self._learning:
            lines.append("the novice is learning ...")
        elif self._discrete:
            a = None if self._novice_action is None else int(self._novice_action)
            names = tuple(getattr(self.task, "action_names", ()))  # Task.action_names: () = unnamed
            proposal = "-" if a is None else f"{names[a]} ({a})" if 0 <= a < len(names) else str(a)
            lines.append(f"novice proposes: {proposal} (blue)   - waiting for you")
        else:
            novice = np.asarray([] if self._novice_action is None else self._novice_action, dtype=float)
            novice_text = " ".join(f"{v:+.2f}" for v in novice.ravel()) or "-"
            mode = "YOU DRIVE (yellow)" if self._intervening else "novice drives (blue)"
            lines.append(f"{mode}   you: steer {self._current[0]:+.2f} throttle {self._current[1]:+.2f}"
                         f"   novice: [{novice_text}]")
        lines.append(self._help() + "   F1/Pause pause   F2 pause at episode end" +
                     (" (on)" if self._pause_at_end else "") + "   Esc stop")
        if self.window.frame is None:
            lines.append("(no rgb rendering: the task was not made with render_mode='rgb_array')")
        return lines

    def _help(self) -> str:
        return ""


__all__ = ["APPROVE", "PAUSE", "PAUSE_AT_END", "PAUSE_KEYS", "RATE", "STOP", "DeviceHuman", "check_display"]
