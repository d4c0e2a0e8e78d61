"""Fixtures shared by the tests of pvp_hitl."""

import pytest

from pvp_hitl.run.trainer import train
from tests.pvp_hitl.fakes import small


@pytest.fixture(scope="session")
def run_dir(tmp_path_factory):
    """A finished 200-step run of :func:`tests.pvp_hitl.fakes.small` (read it, do not change it)."""
    out = tmp_path_factory.mktemp("eco") / "run"
    train(small(), out)
    return out
