"""Watching the X11 connection (:mod:`human_models.devices.x11`): what the Xlib handlers record, without a server."""

from __future__ import annotations

import ctypes

import pytest

from human_models.devices import x11


@pytest.fixture
def state(monkeypatch):
    """A fresh watch state for the handlers to fill (the module's own is the process's)."""
    fresh = {"lost": None, "window": 77, "handlers": [], "lib": None, "ignored": [], "at_exit": False}
    monkeypatch.setattr(x11, "_state", fresh)
    return fresh


def _error(code: int, resource: int, request: int = 12) -> ctypes.c_void_p:
    return ctypes.pointer(x11._XErrorEvent(error_code=code, resourceid=resource, request_code=request))


@pytest.mark.parametrize("code", [x11.BAD_WINDOW, x11.BAD_DRAWABLE])
def test_a_bad_window_naming_the_watched_window_is_the_window_destroyed(state, code):
    assert x11._on_error(0, _error(code, 77)) == 0
    assert x11.lost() == x11.WINDOW_DESTROYED and state["ignored"] == []


@pytest.mark.parametrize(("code", "resource"), [(x11.BAD_WINDOW, 78), (8, 77)], ids=["other window", "BadMatch"])
def test_other_protocol_errors_are_kept_and_ignored(state, code, resource):
    x11._on_error(0, _error(code, resource, request=42))
    assert x11.lost() is None and state["ignored"] == [(code, 42)]


@pytest.mark.parametrize("handler", [lambda: x11._on_io_error(0), lambda: x11._on_io_exit(0, 0)],
                         ids=["io error", "io exit"])
def test_a_broken_connection_is_the_display_lost_and_the_first_reason_stays(state, handler):
    handler()
    assert x11.lost() == x11.DISPLAY_LOST
    state["lost"] = x11.WINDOW_DESTROYED
    handler()
    assert x11.lost() == x11.WINDOW_DESTROYED


def test_watch_installs_nothing_without_an_x11_display_or_window(state):
    state["lost"] = x11.DISPLAY_LOST
    assert x11.watch({}) is False and x11.watch({"display": 5}) is False
    assert x11.lost() is None  # a new watch starts afresh
    assert x11.first_window() and state["handlers"] == []


def test_watch_is_installed_once_per_process(state):
    state["at_exit"] = True
    assert x11.watch({"display": 5, "window": 9}) is False and not x11.first_window()


def test_an_int_display_pointer_is_taken_as_it_is():
    assert x11._display_pointer(1234) == 1234
