"""The display a device human opens: SDL's environment, the headless check, and signal handling.

Imported before pygame initialises anything: SDL would otherwise turn SIGTERM into a QUIT event.
"""

from __future__ import annotations

import os
import signal
import threading

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
os.environ.setdefault("SDL_JOYSTICK_ALLOW_BACKGROUND_EVENTS", "1")
# SDL otherwise turns SIGTERM (and SIGINT, when Python has no handler) into a QUIT event, which the
# device reads as "the person closed the window" and raises StopRequested: a `kill` of the training
# process was then recorded as stopped_by_human. A signal is not the human.
os.environ.setdefault("SDL_NO_SIGNAL_HANDLERS", "1")
try:
    import pygame
except ImportError as err:  # pragma: no cover - depends on the installation
    raise ImportError("human_models.devices needs pygame: pip install pygame-ce") from err


#: SDL video drivers that show nothing to a person (pygame falls back to them without a display).
HEADLESS_DRIVERS = frozenset({"dummy", "offscreen"})

def restore_default_sigterm() -> None:
    """Undo an SDL SIGTERM handler installed before ``SDL_NO_SIGNAL_HANDLERS`` was seen (e.g. by a
    simulator that initialised pygame first), unless Python code installed its own handler."""
    if threading.current_thread() is threading.main_thread() and signal.getsignal(signal.SIGTERM) in (
            signal.SIG_DFL, None):
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


def video_driver() -> str:
    """The SDL video driver pygame uses here (initialising the display module, then leaving it as it was)."""
    was_init = pygame.display.get_init()
    try:
        pygame.display.init()
    except pygame.error:
        return ""
    driver = pygame.display.get_driver()
    if not was_init:
        pygame.display.quit()
    return driver


def check_display(kind: str, allow_headless: bool) -> None:
    """Raise RuntimeError when no person could see the window (SDL's dummy or offscreen driver)."""
    driver = video_driver()
    if driver in HEADLESS_DRIVERS and not allow_headless:
        raise RuntimeError(
            f"{kind} human: no real display (pygame's video driver is {driver!r}), so nobody can see the "
            "window or answer it and act() would wait forever. Run it where a display is available (check "
            "DISPLAY / WAYLAND_DISPLAY and SDL_VIDEODRIVER; Xvfb for scripted key events); in Python, "
            "allow_headless=True accepts a headless driver for input posted by a test."
        )


__all__ = ["HEADLESS_DRIVERS", "check_display", "pygame", "restore_default_sigterm", "video_driver"]
