"""Watching the device window's X11 connection, so that losing it stops the run instead of the process.

Xlib ends the process (``exit(1)``) when the connection to the X server breaks (the server quit, or
another client killed ours: ``XIO: fatal IO error``) and, through its default error handler, on a
protocol error such as ``BadWindow`` (another client destroyed the window). Neither leaves the
trainer a chance to write its checkpoint. :func:`watch` replaces both for SDL's connection: the I/O
error exit handler (libX11 >= 1.8, ``XSetIOErrorExitHandler``) records ``"display_lost"`` and returns,
after which every Xlib call on that connection returns at once; the error handler records
``"window_destroyed"`` for a ``BadWindow`` / ``BadDrawable`` naming the device's window and ignores
other errors (kept in ``_state["ignored"]``). :func:`lost` is what the device reads; it raises ``StopRequested``
with that reason, and the trainer stops as for Esc, with a checkpoint and the reason in ``summary.json``.

SDL cannot close a window whose connection or window is gone (``SDL_DestroyWindow`` waits forever for
the server's UnmapNotify): the device then never closes it, and at interpreter exit, before pygame's own
quit, the process ends with status :data:`LOST_EXIT_STATUS` (1) after flushing stdout and stderr.

Other video drivers (Wayland, Windows, macOS) report a lost window as SDL events, which the device
reads as closing the window; :func:`watch` does nothing there.
"""

from __future__ import annotations

import atexit
import ctypes
import os
import sys
from typing import Any

BAD_WINDOW, BAD_DRAWABLE = 3, 9  # X protocol error codes

DISPLAY_LOST, WINDOW_DESTROYED = "display_lost", "window_destroyed"


class _XErrorEvent(ctypes.Structure):
    _fields_ = [("type", ctypes.c_int), ("display", ctypes.c_void_p), ("resourceid", ctypes.c_ulong),
                ("serial", ctypes.c_ulong), ("error_code", ctypes.c_ubyte), ("request_code", ctypes.c_ubyte),
                ("minor_code", ctypes.c_ubyte)]


_ERROR_HANDLER = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.POINTER(_XErrorEvent))
_EXIT_HANDLER = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)
_IO_HANDLER = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p)

_state: dict[str, Any] = {"lost": None, "window": None, "handlers": [], "lib": None, "ignored": [], "at_exit": False}
LOST_EXIT_STATUS = 1  # what pvp-hitl train and eval exit with after a lost display or window


def _on_error(_display: int, event: Any) -> int:
    e = event.contents
    if e.error_code in (BAD_WINDOW, BAD_DRAWABLE) and e.resourceid == _state["window"]:
        _state["lost"] = _state["lost"] or WINDOW_DESTROYED
    else:  # kept, not printed: after a lost window its other resources fail too
        _state["ignored"].append((int(e.error_code), int(e.request_code)))
    return 0


def _on_io_exit(_display: int, _data: int) -> None:
    _state["lost"] = _state["lost"] or DISPLAY_LOST  # returning instead of exit(1): Xlib calls now fail at once


def _on_io_error(_display: int) -> int:
    _state["lost"] = _state["lost"] or DISPLAY_LOST  # instead of Xlib's "XIO: fatal IO error" lines
    return 0


def _libx11() -> Any:
    if _state["lib"] is None:
        _state["lib"] = ctypes.CDLL("libX11.so.6")  # the copy SDL loaded (same soname)
    return _state["lib"]


def _display_pointer(capsule: Any) -> int | None:
    """The ``Display *`` in pygame's ``get_wm_info()["display"]`` (a capsule, or an int in older pygames)."""
    if isinstance(capsule, int):
        return capsule
    api = ctypes.pythonapi
    api.PyCapsule_GetName.restype, api.PyCapsule_GetName.argtypes = ctypes.c_char_p, [ctypes.py_object]
    api.PyCapsule_GetPointer.restype = ctypes.c_void_p
    api.PyCapsule_GetPointer.argtypes = [ctypes.py_object, ctypes.c_char_p]
    try:
        return api.PyCapsule_GetPointer(capsule, api.PyCapsule_GetName(capsule))
    except (TypeError, ValueError):
        return None


def _leave_at_exit() -> None:
    """At interpreter exit, after a lost display or window: end the process before pygame's own quit, whose
    SDL_DestroyWindow waits forever for the server's UnmapNotify (``XIfEvent``) on that connection."""
    if _state["lost"] is not None:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):
                pass
        os._exit(LOST_EXIT_STATUS)


def watch(wm_info: dict[str, Any]) -> bool:
    """Install the handlers for the X11 window ``wm_info`` (pygame's ``display.get_wm_info()``); False where it
    cannot (not X11, no libX11 1.8), and a lost connection then still ends the process as before."""
    _state["lost"] = None
    display, window = wm_info.get("display"), wm_info.get("window")
    if display is None or window is None or _state["at_exit"]:
        return False  # once per process (window.py: a reopened display's get_wm_info() crashed)
    try:
        lib = _libx11()
        pointer = _display_pointer(display)
        if not pointer or not hasattr(lib, "XSetIOErrorExitHandler"):
            return False
    except OSError:
        return False
    on_error, on_io, on_exit = _ERROR_HANDLER(_on_error), _IO_HANDLER(_on_io_error), _EXIT_HANDLER(_on_io_exit)
    _state["handlers"] = [on_error, on_io, on_exit]  # referenced while Xlib may call them
    _state["window"] = int(window)
    lib.XSetErrorHandler.restype, lib.XSetErrorHandler.argtypes = ctypes.c_void_p, [_ERROR_HANDLER]
    lib.XSetErrorHandler(on_error)
    lib.XSetIOErrorHandler.restype, lib.XSetIOErrorHandler.argtypes = ctypes.c_void_p, [_IO_HANDLER]
    lib.XSetIOErrorHandler(on_io)  # libX11 >= 1.8: returning from it is allowed, the exit handler comes next
    lib.XSetIOErrorExitHandler.restype = None
    lib.XSetIOErrorExitHandler.argtypes = [ctypes.c_void_p, _EXIT_HANDLER, ctypes.c_void_p]
    lib.XSetIOErrorExitHandler(ctypes.c_void_p(pointer), on_exit, None)
    if not _state["at_exit"]:
        atexit.register(_leave_at_exit)  # after pygame's registration, so it runs first
        _state["at_exit"] = True
    return True


def first_window() -> bool:
    """Whether no window of this process was watched yet (:func:`watch` is installed once per process)."""
    return not _state["at_exit"]


def lost() -> str | None:
    """``"display_lost"`` or ``"window_destroyed"`` once that happened to the watched window, else None."""
    return _state["lost"]


__all__ = ["DISPLAY_LOST", "WINDOW_DESTROYED", "lost", "watch"]
