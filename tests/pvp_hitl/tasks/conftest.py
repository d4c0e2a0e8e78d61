"""Fixtures of the task tests."""

import pytest

OFFLINE = "PVP_HITL_METADRIVE_OFFLINE"


@pytest.fixture
def md(monkeypatch):
    """The metadrive module, with the offline mode on for every task made in the test."""
    module = pytest.importorskip("metadrive")  # the metadrive extra: CI installs it, so this runs there
    monkeypatch.setenv(OFFLINE, "1")
    return module
