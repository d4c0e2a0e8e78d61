"""Test helpers for stopping runs: a task that asks for a stop at a given step, and real signals to a
``pvp-hitl`` subprocess."""

from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path

from pvp_hitl.run.signals import request_stop
from pvp_hitl.tasks.minigrid import EmptyRandom6x6


class StopAt(EmptyRandom6x6):
    """minigrid-empty that asks its run to stop, as ``times`` SIGINTs would, during its ``at``-th step; the
    evaluation's copies (``type(task)()``) never do."""

    at: int | None = None
    times = 1

    def _step(self, action):
        out = super()._step(action)
        self.steps = getattr(self, "steps", 0) + 1
        if self.at is not None and self.steps == self.at:
            for _ in range(self.times):
                request_stop(signal.SIGINT)
        return out


def stop_at(at: int, times: int = 1) -> StopAt:
    task = StopAt()
    task.at, task.times = at, times
    return task


def default_sigint() -> None:
    """``preexec_fn``: the child gets Python's usual SIGINT even where this process ignores it (a background job)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def lines(path: Path) -> int:
    return sum(1 for _ in open(path, "rb")) if path.exists() else 0


def wait_until(proc: subprocess.Popen, ready, timeout: float = 150) -> None:
    """Wait until ``ready()`` holds while ``proc`` runs; fail if it ends first or the time runs out."""
    deadline = time.time() + timeout
    while time.time() < deadline and proc.poll() is None:
        if ready():
            return
        time.sleep(0.05)
    proc.kill()
    raise AssertionError(f"not ready before the process ended (status {proc.poll()}) or {timeout} s passed")
