"""human_models/attention.py: the step clock, the fatigue ramps and the attentive / lapsed chain."""

import numpy as np
import pytest

from human_models.attention import Clock, Lapses, Ramp, lapse_transitions


def test_the_lapse_chain_has_stationary_miss_rate_kappa_and_mean_lapse_length_L():
    p, q = lapse_transitions(0.3, 5.0)
    assert p / (p + q) == pytest.approx(0.3) and 1 / q == pytest.approx(5.0)
    assert lapse_transitions(0.3, 1 / 0.7) == pytest.approx((0.3, 0.7))  # L = 1/(1 - kappa): the i.i.d. human
    rng, chain = np.random.default_rng(0), Lapses(5.0)
    assert all(chain.step(rng, 1.0) for _ in range(50)) and not any(chain.step(rng, 0.0) for _ in range(50))


def test_a_fatigue_ramp_runs_from_start_at_step_0_to_end_at_the_last_step():
    r = Ramp(0.0, 4.0, horizon=101)
    assert (r.at(0), r.at(50), r.at(100), r.at(500)) == (0.0, 2.0, 4.0, 4.0)
    assert [r.steps_at(g) for g in (0, 12, 13, 100)] == [0, 0, 1, 4]  # rounded half up
    with pytest.raises(ValueError, match="needs the run's step budget"):
        Ramp(0.1, 0.5, horizon=None)


def test_the_clock_gives_the_current_step_then_advances():
    clock = Clock()
    assert [clock.tick() for _ in range(3)] == [0, 1, 2] and clock.step == 3


def test_a_constant_ramp_is_its_start_at_every_step():
    r = Ramp(0.25)
    assert r.at(0) == r.at(10**6) == 0.25 and r.fraction(7) == 0.0 and Ramp(1.5).steps_at(3) == 2


def test_a_simulated_chain_misses_a_fraction_kappa_of_steps_in_lapses_of_mean_length_L():
    rng, chain = np.random.default_rng(3), Lapses(4.0)
    lapsed = np.array([chain.step(rng, 0.2) for _ in range(200_000)])
    starts = np.flatnonzero(np.diff(lapsed.astype(int)) == 1)
    assert lapsed.mean() == pytest.approx(0.2, abs=0.01)
    assert lapsed.sum() / max(len(starts), 1) == pytest.approx(4.0, rel=0.05)


def test_the_first_step_draws_from_the_stationary_law():
    firsts = [Lapses(10.0).step(np.random.default_rng(s), 0.3) for s in range(4000)]
    assert np.mean(firsts) == pytest.approx(0.3, abs=0.03)
