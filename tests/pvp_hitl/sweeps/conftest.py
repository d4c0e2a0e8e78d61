"""Fixtures of the sweep tests: one 2x2x2 sweep on the local pool, shared by the files that read it."""

from __future__ import annotations

import pytest

from pvp_hitl.sweeps import driver
from tests.pvp_hitl.sweeps.tiny import GRID, spec


@pytest.fixture(scope="session")
def grid(tmp_path_factory):
    """The 2x2x2 sweep of ``GRID`` (8 runs, 2 workers) run once: its output directory and the driver's frame."""
    out = tmp_path_factory.mktemp("grid")
    df = driver.run(spec(GRID), out, workers=2, progress=False)
    return out, df

