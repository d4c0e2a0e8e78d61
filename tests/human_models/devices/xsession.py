"""A real X display for the device tests: Xvfb on a free display, key events by xdotool (XTEST, as a keyboard
sends them), and what a window manager or another client does to a window, through libX11 (ctypes): the close
button's WM_DELETE_WINDOW, XDestroyWindow, a screenshot of the screen.
"""

from __future__ import annotations

import csv
import ctypes
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[3]
NEEDED = ("Xvfb", "xdotool")
#: rows of the exit-path table (README, "A real person at the keyboard"), one per exit path driven (conftest writes it)
EXIT_ROWS: list[dict] = []


def missing_tools() -> list[str]:
    return [tool for tool in NEEDED if shutil.which(tool) is None]


class Xvfb:
    """An X server on a free display (``-displayfd``: the server picks the number)."""

    def __init__(self, width: int = 800, height: int = 600) -> None:
        read, write = os.pipe()
        self.proc = subprocess.Popen(["Xvfb", "-displayfd", str(write), "-screen", "0", f"{width}x{height}x24",
                                      "-nolisten", "tcp", "-noreset"], pass_fds=(write,),
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.close(write)
        with os.fdopen(read) as f:
            number = f.readline().strip()
        if not number:
            raise RuntimeError(f"Xvfb did not start (exit status {self.proc.poll()})")
        self.display = f":{number}"

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            self.proc.wait(10)


class _XImage(ctypes.Structure):
    _fields_ = [("width", ctypes.c_int), ("height", ctypes.c_int), ("xoffset", ctypes.c_int),
                ("format", ctypes.c_int), ("data", ctypes.c_void_p), ("byte_order", ctypes.c_int),
                ("bitmap_unit", ctypes.c_int), ("bitmap_bit_order", ctypes.c_int), ("bitmap_pad", ctypes.c_int),
                ("depth", ctypes.c_int), ("bytes_per_line", ctypes.c_int), ("bits_per_pixel", ctypes.c_int)]


class _ClientMessage(ctypes.Structure):
    _fields_ = [("type", ctypes.c_int), ("serial", ctypes.c_ulong), ("send_event", ctypes.c_int),
                ("display", ctypes.c_void_p), ("window", ctypes.c_ulong), ("message_type", ctypes.c_ulong),
                ("format", ctypes.c_int), ("data", ctypes.c_long * 5), ("pad", ctypes.c_long * 12)]


class XClient:
    """Another client of ``display``: what a window manager or another program does to the device's window."""

    def __init__(self, display: str) -> None:
        self.lib = lib = ctypes.CDLL("libX11.so.6")
        lib.XOpenDisplay.restype, lib.XOpenDisplay.argtypes = ctypes.c_void_p, [ctypes.c_char_p]
        lib.XDefaultRootWindow.restype, lib.XDefaultRootWindow.argtypes = ctypes.c_ulong, [ctypes.c_void_p]
        lib.XInternAtom.restype = ctypes.c_ulong
        lib.XInternAtom.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int]
        lib.XGetImage.restype = ctypes.POINTER(_XImage)
        lib.XGetImage.argtypes = [ctypes.c_void_p, ctypes.c_ulong, ctypes.c_int, ctypes.c_int, ctypes.c_uint,
                                  ctypes.c_uint, ctypes.c_ulong, ctypes.c_int]
        lib.XSendEvent.argtypes = [ctypes.c_void_p, ctypes.c_ulong, ctypes.c_int, ctypes.c_long, ctypes.c_void_p]
        for name in ("XDestroyWindow", "XFlush", "XSync", "XCloseDisplay"):
            getattr(lib, name).argtypes = [ctypes.c_void_p] + ([ctypes.c_ulong] if name == "XDestroyWindow" else
                                                              [ctypes.c_int] if name == "XSync" else [])
        self.dpy = lib.XOpenDisplay(display.encode())
        if not self.dpy:
            raise RuntimeError(f"cannot open display {display}")

    def close_button(self, window: int) -> None:
        """What a window manager sends when the person clicks the close button: WM_DELETE_WINDOW."""
        lib, ev = self.lib, _ClientMessage()
        ev.type, ev.window, ev.format = 33, window, 32  # ClientMessage
        ev.message_type = lib.XInternAtom(self.dpy, b"WM_PROTOCOLS", 0)
        ev.data[0], ev.data[1] = lib.XInternAtom(self.dpy, b"WM_DELETE_WINDOW", 0), 0
        lib.XSendEvent(self.dpy, window, 0, 0, ctypes.byref(ev))
        lib.XSync(self.dpy, 0)

    def destroy(self, window: int) -> None:
        self.lib.XDestroyWindow(self.dpy, window)
        self.lib.XSync(self.dpy, 0)

    def screenshot(self, width: int, height: int) -> np.ndarray:
        """The screen's top-left ``width`` x ``height`` pixels as RGB (a 24-bit TrueColor Xvfb screen)."""
        lib = self.lib
        image = lib.XGetImage(self.dpy, lib.XDefaultRootWindow(self.dpy), 0, 0, width, height, 0xFFFFFFFF, 2)
        img = image.contents
        raw = np.frombuffer(ctypes.string_at(img.data, img.bytes_per_line * img.height), dtype=np.uint8)
        pixels = raw.reshape(img.height, img.bytes_per_line)[:, :img.width * 4].reshape(img.height, img.width, 4)
        return np.ascontiguousarray(pixels[:, :, 2::-1])  # BGRX -> RGB

    def close(self) -> None:
        self.lib.XCloseDisplay(self.dpy)


def xdotool(display: str, *args: str, timeout: float = 20) -> str:
    out = subprocess.run(["xdotool", *args], env={**os.environ, "DISPLAY": display}, capture_output=True,
                         text=True, timeout=timeout)
    if out.returncode != 0:
        raise RuntimeError(f"xdotool {' '.join(args)}: {out.stderr.strip()}")
    return out.stdout.strip()


class PersonRun:
    """``pvp-hitl train ARGS`` (or ``eval``) with a keyboard human in a real window on ``display``."""

    def __init__(self, display: str, run_dir: Path, args: list[str]) -> None:
        self.display, self.dir = display, Path(run_dir)
        env = {k: v for k, v in os.environ.items() if k != "SDL_VIDEODRIVER"}  # the suite's dummy driver
        env.update(DISPLAY=display, SDL_AUDIODRIVER="dummy", PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
        self.proc = subprocess.Popen([sys.executable, "-m", "pvp_hitl.cli", *args], cwd=ROOT, env=env,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.window = 0
        self.stdout = self.stderr = ""

    def find_window(self, timeout: float = 180) -> int:
        """Wait for the device's window, give it the keyboard focus; its X id."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                self.wait()
                raise RuntimeError(f"the run ended (rc {self.proc.returncode}) before its window: {self.stderr}")
            try:
                ids = xdotool(self.display, "search", "--onlyvisible", "--pid", str(self.proc.pid), timeout=5).split()
            except RuntimeError:  # none yet
                ids = []
            if ids:
                self.window = int(ids[0])
                xdotool(self.display, "windowfocus", "--sync", str(self.window))
                return self.window
            time.sleep(0.2)
        raise TimeoutError(f"no window of process {self.proc.pid} on {self.display} after {timeout} s")

    def key(self, *names: str) -> None:
        xdotool(self.display, "key", *names)

    def keydown(self, *names: str) -> None:
        xdotool(self.display, "keydown", *names)

    def keyup(self, *names: str) -> None:
        xdotool(self.display, "keyup", *names)

    def rows(self) -> list[dict[str, str]]:
        path = self.dir / "steps.csv"
        if not path.exists():
            return []
        with open(path, newline="") as f:
            return [row for row in csv.DictReader(f) if row.get("step")]

    def wait_rows(self, n: int, timeout: float = 60) -> list[dict[str, str]]:
        deadline = time.monotonic() + timeout
        while len(rows := self.rows()) < n:
            if time.monotonic() > deadline or self.proc.poll() is not None:
                self.stop()
                raise TimeoutError(f"{len(rows)} rows in steps.csv, waited for {n} (rc {self.proc.returncode}); "
                                   f"stderr: {self.stderr[-3000:]}")
            time.sleep(0.02)
        return rows

    def press_each(self, keys: list[str], start: int = 0) -> list[dict[str, str]]:
        """Press each key once the previous one's step is in steps.csv (one key answers one step)."""
        for i, key in enumerate(keys):
            self.key(key)
            self.wait_rows(start + i + 1)
        return self.rows()

    def signal(self, signum: int = signal.SIGINT) -> None:
        self.proc.send_signal(signum)

    def stop(self) -> None:
        """Kill the run (a test that failed) and keep its output."""
        if self.proc.poll() is None:
            self.proc.kill()
        self.wait()

    def wait(self, timeout: float = 180) -> int:
        self.stdout, self.stderr = self.proc.communicate(timeout=timeout)
        return self.proc.returncode

    def summary(self) -> dict:
        return json.loads((self.dir / "summary.json").read_text())
