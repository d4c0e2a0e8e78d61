"""Fixtures of the device tests: headless devices bound to a task (SDL's dummy driver, :mod:`headless`); for the
real-window tests, an X server per test and the exit-path table they fill."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from tests.human_models.devices import headless
from tests.human_models.devices.xsession import EXIT_ROWS, Xvfb, missing_tools


@pytest.fixture
def devices():
    """Build devices bound to a task, with an empty event queue; closes them afterwards."""
    from human_models.devices import KeyboardHuman  # after headless has set SDL's dummy driver

    made = []

    def make(cls=KeyboardHuman, task=None, **kwargs):
        kwargs = {"countdown": 0, "end_hold": 0, **kwargs}  # no waiting unless a test asks for it
        human = cls(allow_headless=True, **kwargs)
        made.append(human)
        if task is not None:
            human.bind(task)
            headless.pygame.event.clear()  # the window's own events (focus, exposure)
        return human

    yield make
    for human in made:
        human.close()


@pytest.fixture
def xvfb():
    """A fresh Xvfb; skipped, naming what is missing, only where none can be had (``.ci/run`` installs it and sets
    PVP_HITL_REAL_WINDOW=required, which turns the skip into a failure)."""
    missing = missing_tools()
    if missing:
        reason = (f"no X server for the real-window tests: {', '.join(missing)} not installed "
                  "(apt-get install xvfb xdotool; .ci/run does)")
        if os.environ.get("PVP_HITL_REAL_WINDOW") == "required":
            pytest.fail(reason)
        pytest.skip(reason)
    server = Xvfb()
    yield server
    server.stop()


@pytest.fixture(scope="session", autouse=True)
def exit_table():
    """With PVP_HITL_EXIT_TABLE=FILE, the exit-path table the tests measured goes to FILE (markdown)."""
    yield
    path = os.environ.get("PVP_HITL_EXIT_TABLE")
    if path and EXIT_ROWS:
        head = "| exit path | how it was made | exit code | checkpoint at | summary `stopped_by` | `--resume` |\n"
        rule = "|---|---|---|---|---|---|\n"
        body = "".join(f"| {r['path']} | {r['how']} | {r['rc']} | {r['checkpoint']} | {r['stopped_by']} | "
                       f"{r['resume']} |\n" for r in sorted(EXIT_ROWS, key=lambda r: r["order"]))
        Path(path).write_text(head + rule + body)
