"""Fixtures of the analysis tests."""

import pytest

from tests.analysis.analysis_logs import simulate_human


@pytest.fixture
def steps():
    """A small step log of a simulated human with a delay, lapses and errors (5 episodes of 10 steps)."""
    return simulate_human(n_episodes=5, horizon=10, p_violate=0.5, delay=1, kappa=0.2, epsilon=0.1, seed=2)
