"""Fixtures shared by the whole suite."""

import signal

import pytest

import pvp_hitl  # noqa: F401 - before any test module imports numpy: its BLAS kernel (pvp_hitl/_blas.py)


@pytest.fixture(autouse=True)
def default_signal_handlers():
    """Each test starts with Python's default SIGINT and SIGTERM handlers, whatever the shell that started
    pytest did: a background job of a non-interactive shell inherits SIGINT ignored, and a run keeps an
    ignored signal ignored (docs/design.md, "Stopping a run"), so the signal tests would test the shell."""
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    yield
    for s, handler in saved.items():
        signal.signal(s, handler)
