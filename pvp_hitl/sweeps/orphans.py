"""Sweep processes stop when their driver dies (docs/design.md, "Sweeps").

A killed driver (SIGKILL, OOM) cannot shut its pool down. So every process below it arranges its
own end: the fork server and each worker ask the kernel for a signal when their parent dies
(``PR_SET_PDEATHSIG``), and each worker also polls the driver's pid once a second (the fork server
is the workers' parent, not the driver). A worker killed mid-run leaves its run resumable from the
last checkpoint; its run lock dies with it. A worker uses SIGKILL for both: it ignores SIGTERM (it
follows its driver's stop requests, :mod:`pvp_hitl.run.signals`).

Importing :mod:`pvp_hitl.sweeps.forkserver_guard` (only the fork server does, through the preload
list) applies the first rule to the fork server itself.
"""

from __future__ import annotations

import ctypes
import os
import signal
import threading
import time

PR_SET_PDEATHSIG = 1


def die_with_parent(sig: int = signal.SIGTERM) -> bool:
    """Ask the kernel to send ``sig`` to this process when its parent dies (Linux); False elsewhere."""
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
    except OSError:
        return False
    parent = os.getppid()
    ok = libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0
    if ok and os.getppid() != parent:  # the parent died before the request: act now
        os.kill(os.getpid(), sig)
    return ok


def watch_driver(pid: int, interval: float = 1.0) -> threading.Thread:
    """A daemon thread that terminates this process once process ``pid`` is gone."""

    def watch() -> None:
        while True:
            time.sleep(interval)
            try:
                os.kill(pid, 0)
            except ProcessLookupError:
                os.kill(os.getpid(), signal.SIGKILL)
                return
            except PermissionError:  # alive, owned by someone else
                pass

    thread = threading.Thread(target=watch, name="pvp-hitl-driver-watch", daemon=True)
    thread.start()
    return thread
