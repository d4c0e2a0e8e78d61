"""Driving the devices headless: SDL's dummy video driver and posted pygame events. Imported (by package path) before
pygame opens anything: the conftest's ``devices`` fixture and the device tests use it. The real-window tests drop the
dummy driver from their subprocesses' environment (:mod:`tests.human_models.devices.xsession`)."""

from __future__ import annotations

import os

os.environ["SDL_VIDEODRIVER"] = "dummy"
os.environ["SDL_AUDIODRIVER"] = "dummy"

import threading  # noqa: E402
from collections.abc import Callable  # noqa: E402

import pygame  # noqa: E402

TIMEOUT = 5.0  # a blocking bug fails the test instead of hanging the suite


def press(*keys: int) -> None:
    """Post a key-down event for each of ``keys``."""
    for key in keys:
        pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=key))


def release(*keys: int) -> None:
    """Post a key-up event for each of ``keys``."""
    for key in keys:
        pygame.event.post(pygame.event.Event(pygame.KEYUP, key=key))


def in_thread(fn: Callable[[], object]) -> tuple[threading.Thread, dict]:
    """Run ``fn`` in a daemon thread; its value (``"value"``) or exception (``"error"``) lands in the dict."""
    out: dict = {}

    def target() -> None:
        try:
            out["value"] = fn()
        except BaseException as err:  # noqa: BLE001 - reported to the test
            out["error"] = err

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    return thread, out


def after(seconds: float, *keys: int) -> threading.Timer:
    """Post key presses from a timer thread (events only: drawing stays in the test's thread)."""
    timer = threading.Timer(seconds, press, keys)
    timer.start()
    return timer
