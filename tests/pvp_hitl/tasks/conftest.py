"""Fixtures of the task tests."""

import pytest

from tests.extras import require

OFFLINE = "PVP_HITL_METADRIVE_OFFLINE"


@pytest.fixture
def md(monkeypatch):
    """The metadrive module, with the offline mode on for every task made in the test."""
    module = require("metadrive", "metadrive")  # CI installs the extra and requires it: this runs there
    monkeypatch.setenv(OFFLINE, "1")
    return module
