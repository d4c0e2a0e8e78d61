"""A device's input as commands: the pending pygame events and the device's polled state, the stops they cause.

The key map is in :mod:`human_models.devices`; the keys of each device in its module.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

from human_models.devices import x11
from human_models.devices.display import pygame
from human_models.protocol import StopRequested

APPROVE, PAUSE, PAUSE_AT_END, STOP = "approve", "pause", "pause_at_end", "stop"
Command = int | str  # an action index (a discrete take-over), APPROVE, PAUSE, PAUSE_AT_END or STOP

#: keys no task uses for an action: the same on every task
PAUSE_KEYS = frozenset({pygame.K_F1, pygame.K_PAUSE})
PAUSE_AT_END_KEYS = frozenset({pygame.K_F2})
#: how each ``stopped_by`` reads in the StopRequested message
STOP_MESSAGES = {"human": "pressed Esc", "window_closed": "closed the window",
                 x11.WINDOW_DESTROYED: "lost its window (destroyed by another client)",
                 x11.DISPLAY_LOST: "lost the display (the connection to the display server ended)",
                 "SIGINT": "stopped by SIGINT", "SIGTERM": "stopped by SIGTERM"}


class DeviceInput:
    """The input half of :class:`~human_models.devices.base.DeviceHuman` (a mixin: it reads ``kind``, ``window``,
    ``_discrete``, ``_stop`` and ``_pause_at_end`` there, and calls its ``_pause``)."""

    kind: str
    window: Any
    _discrete: bool
    _stop: str | None
    _pause_at_end: bool
    _pause: Callable[[], None]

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

    def _stop_now(self, how: str) -> None:
        raise StopRequested(f"{self.kind} human {STOP_MESSAGES[how]}", stopped_by=how)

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


__all__ = ["APPROVE", "PAUSE", "PAUSE_AT_END", "PAUSE_AT_END_KEYS", "PAUSE_KEYS", "STOP", "STOP_MESSAGES", "Command",
           "DeviceInput"]
