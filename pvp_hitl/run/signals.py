"""Stopping a run cleanly on SIGINT or SIGTERM (docs/design.md, "Stopping a run").

While a run trains (:meth:`~pvp_hitl.run.trainer.Trainer.run`, a group, a sweep's driver),
:func:`stop_on_signals` turns a signal into a request that the loop reads between steps:

1. the first SIGINT or SIGTERM asks for a stop (:func:`stop_requested`): the run ends at an episode
   boundary if one comes soon, else at the current step, with a checkpoint and ``summary.json``;
2. a second one asks to stop at the current step (:func:`stop_now`);
3. a third one goes to the handler that was there before (Python's ``KeyboardInterrupt``, the CLI's
   :func:`raise_on_sigterm`): the process stops at once and the run resumes from its last periodic
   checkpoint.

While a run waits for a person at a device (:func:`interrupting`), a signal also raises, so that the
wait ends at once (as the person's Esc does). A sweep worker does not count signals of its own: it
:func:`follow` s its driver's requests, which the driver publishes in shared memory, so a Ctrl-C that
reaches the driver and its workers counts once.
"""

from __future__ import annotations

import os
import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
NAMES = tuple(s.name for s in STOP_SIGNALS)

_state: dict[str, Any] = {"level": 0, "signum": 0, "active": False, "raise": None, "tell": None}
_source: Callable[[], tuple[int, int]] | None = None  # a sweep worker: its driver's (level, signum)


class Stopped(Exception):
    """A command that a signal stopped after it saved its state (``name``: SIGINT or SIGTERM)."""

    def __init__(self, name: str, message: str) -> None:
        super().__init__(message)
        self.name = name

    @property
    def exit_status(self) -> int:
        return exit_status(self.name)


class Interrupted(BaseException):
    """SIGTERM outside a run, or a third signal: the command stops at once (as ``KeyboardInterrupt`` does)."""

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.name = name


def exit_status(name: str) -> int:
    """The shell's status of a process stopped by signal ``name``: 130 for SIGINT, 143 for SIGTERM."""
    return 128 + signal.Signals[name].value


def interrupted(summary: dict[str, Any] | None) -> bool:
    """Whether ``summary`` (a run's summary.json) is of a run a signal stopped before its last step."""
    return isinstance(summary, dict) and summary.get("stopped_by") in NAMES


def _current() -> tuple[int, int]:
    return _source() if _source is not None else (_state["level"], _state["signum"])


def stop_requested() -> str | None:
    """The name of the signal that asked this process to stop, or None."""
    level, signum = _current()
    return signal.Signals(signum).name if level >= 1 else None


def stop_now() -> bool:
    """Whether a second signal asked to stop at the current step."""
    return _current()[0] >= 2


def request_stop(signum: int = signal.SIGINT) -> None:
    """Record a stop request as the handler does for signal ``signum`` (tests, callers that stop a run)."""
    if _state["level"] == 0:
        _state["signum"] = int(signum)
    _state["level"] += 1


def follow(source: Callable[[], tuple[int, int]]) -> None:
    """Take this process's stop requests from ``source`` (its driver's ``(level, signum)``) and let its own
    SIGINT and SIGTERM do nothing (a sweep worker, :mod:`pvp_hitl.sweeps.backends`)."""
    global _source
    _source = source
    for sig in STOP_SIGNALS:
        signal.signal(sig, lambda *_: None)


@contextmanager
def stop_on_signals(escalate_after: int = 2) -> Iterator[None]:
    """Record SIGINT and SIGTERM as stop requests; after ``escalate_after`` of them the next one goes to the
    handler that was installed before. Nested uses, other threads and a follower leave the handlers alone;
    a signal the process ignores (``SIG_IGN``, e.g. a shell's background job) stays ignored."""
    if _state["active"] or _source is not None or threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {sig: signal.getsignal(sig) for sig in STOP_SIGNALS}

    def handler(signum: int, frame: Any) -> None:
        if _state["level"] < escalate_after:
            request_stop(signum)
            if _state["tell"] is not None:
                _state["tell"](signal.Signals(signum).name)
            if _state["raise"] is not None:
                raise _state["raise"](f"stopped by {signal.Signals(signum).name}")
            return
        before = previous[signal.Signals(signum)]
        if callable(before):
            before(signum, frame)
        elif before == signal.SIG_DFL:
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)

    _state.update(level=0, signum=0, active=True)
    try:
        for sig, before in previous.items():
            if before != signal.SIG_IGN:
                signal.signal(sig, handler)
        yield
    finally:
        for sig, before in previous.items():
            if before != signal.SIG_IGN and before is not None:
                signal.signal(sig, before)
        _state.update(level=0, signum=0, active=False)


@contextmanager
def interrupting(error: type[BaseException], when: bool = True,
                 tell: Callable[[str], None] | None = None) -> Iterator[None]:
    """While in this block (if ``when``), a stop signal is recorded and raises ``error`` (a wait on a person);
    so does a stop requested before it, which came too late for the caller's check (the wait would never end).
    The handler first calls ``tell(name)`` (a device's ``request_stop``), so that the wait still ends where the
    raised ``error`` is swallowed on its way (an ``except Exception`` in code the wait calls)."""
    before = _state["raise"], _state["tell"]
    if when:
        _state["raise"], _state["tell"] = error, tell
    try:
        if when and (name := stop_requested()) is not None:
            raise error(f"stopped by {name}")
        yield
    finally:
        _state["raise"], _state["tell"] = before


def _raise_interrupted(signum: int, _frame: Any) -> None:
    raise Interrupted(signal.Signals(signum).name)


@contextmanager
def raise_on_sigterm() -> Iterator[None]:
    """SIGTERM raises :class:`Interrupted` (as SIGINT raises ``KeyboardInterrupt``), so that a command
    stopped outside a run ends with one line; unless SIGTERM is ignored, or this is not the main thread."""
    if threading.current_thread() is not threading.main_thread() or \
            signal.getsignal(signal.SIGTERM) == signal.SIG_IGN:
        yield
        return
    before = signal.signal(signal.SIGTERM, _raise_interrupted)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, before if before is not None else signal.SIG_DFL)


__all__ = ["Interrupted", "NAMES", "STOP_SIGNALS", "Stopped", "exit_status", "follow", "interrupted", "interrupting",
           "raise_on_sigterm", "request_stop", "stop_now", "stop_on_signals", "stop_requested"]
