"""The bound: where the uniform weighting fails, what delay does, and the params bound at 99%."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from analysis_logs import frame_from_arrays, merged_config, simulate_human, write_run
from hypothesis import given, settings
from hypothesis import strategies as st

from analysis.bound import NOTE, check, reports_frame

FIELDS = ("S", "W", "psi", "kappa_hat", "epsilon_hat", "kappa_eff", "bound_measured", "bound_params",
          "holds_measured", "holds_params", "gamma")


def early_violation_log(n_episodes=20, length=500):
    """Each long episode: one missed novice violation at t=0, nothing else."""
    n = n_episodes * length
    cn = np.zeros(n)
    cn[::length] = 1
    return frame_from_arrays([length] * n_episodes, np.zeros(n), cn, np.zeros(n))


def test_uniform_weighting_fails_where_discounted_holds():
    gamma = 0.99
    rep = check(early_violation_log(), gamma=gamma)
    d, u = rep.discounted, rep.uniform
    assert d.S.value == pytest.approx(1.0)
    assert u.lhs.value == pytest.approx(1.0)  # both blocks compare the discounted S
    assert u.kappa_hat.value == pytest.approx(1 / 500)
    assert u.bound_measured.value == pytest.approx((1 / 500) / (1 - gamma))  # 0.2 < 1
    assert d.holds_measured is True
    assert u.holds_measured is False
    # the uniform identity is still exact: S_u = W_u * rate_u = 500 * 1/500
    assert u.S.value == pytest.approx(1.0) and u.W.value == pytest.approx(500)


def test_uniform_params_bound_fails_on_early_takeovers():
    """Takeovers in the first 10 steps of 1000-step episodes; the human errs on half its steps."""
    length, n_episodes = 1000, 30
    i = np.tile((np.arange(length) < 10).astype(int), n_episodes)
    ch = np.tile(((np.arange(length) < 10) & (np.arange(length) % 2 == 0)).astype(int), n_episodes)
    df = frame_from_arrays([length] * n_episodes, i, i, ch)
    rep = check(df, gamma=0.99, epsilon=0.6, kappa=0.0)  # the human's true error rate 0.5 <= 0.6
    assert rep.discounted.holds_params is True
    assert rep.uniform.holds_params is False
    assert rep.uniform.psi.value == pytest.approx(0.01)


def test_delay_breaks_the_nominal_kappa_bound():
    df = simulate_human(n_episodes=200, horizon=40, p_violate=0.3, delay=3, kappa=0.0, epsilon=0.0, seed=1)
    rep = check(df, gamma=0.95, epsilon=0.0, kappa=0.0)
    d = rep.discounted
    assert d.bound_params.value == 0.0 and d.S.value > 0
    assert d.holds_params is False
    assert d.kappa_eff.value > 0
    assert d.S.value <= d.bound_eff.value
    assert d.holds_eff is True


def test_no_delay_no_miss_no_error_means_no_violation():
    """Control for the delay test: with d = 0 the same human catches every violation at once."""
    df = simulate_human(n_episodes=200, horizon=40, p_violate=0.3, delay=0, kappa=0.0, epsilon=0.0, seed=1)
    rep = check(df, gamma=0.95, epsilon=0.0, kappa=0.0)
    assert rep.discounted.S.value == 0.0
    assert rep.discounted.kappa_eff.value == 0.0
    assert rep.discounted.holds_params is True


@settings(max_examples=25, deadline=None, derandomize=True)
@given(delay=st.integers(1, 6), p=st.floats(0.05, 0.6), gamma=st.floats(0.8, 0.99), seed=st.integers(0, 1000))
def test_delayed_human_effective_miss_bound(delay, p, gamma, seed):
    df = simulate_human(n_episodes=60, horizon=30, p_violate=p, delay=delay, kappa=0.0, epsilon=0.0,
                        seed=seed)
    rep = check(df, gamma=gamma, epsilon=0.0, kappa=0.0, n_resamples=300)
    d = rep.discounted
    # the first violation of an episode is always missed (the takeover starts `delay` steps later)
    assert d.S.value > d.bound_params.value == 0.0
    assert d.holds_params is False
    # exact: S = W kappa_hat <= W kappa_eff <= kappa_eff / (1 - gamma)
    assert d.S.value <= d.bound_eff.value
    assert d.holds_eff is True


@settings(max_examples=30, deadline=None, derandomize=True)
@given(kappa=st.floats(0, 0.5), epsilon=st.floats(0, 0.5), p=st.floats(0.05, 0.9), gamma=st.floats(0.8, 0.99),
       p_end=st.sampled_from([0.0, 0.05, 0.2]), seed=st.integers(0, 10_000))
def test_params_bound_holds_for_an_undelayed_human(kappa, epsilon, p, gamma, p_end, seed):
    df = simulate_human(n_episodes=80, horizon=40, p_violate=p, delay=0, kappa=kappa, epsilon=epsilon,
                        p_end=p_end, seed=seed)
    rep = check(df, gamma=gamma, epsilon=epsilon, kappa=kappa, n_resamples=400)
    assert rep.discounted.holds_params is True
    assert rep.discounted.holds_eff is True


def test_report_fields_and_json(tmp_path):
    df = simulate_human(n_episodes=30, horizon=20, p_violate=0.4, delay=2, kappa=0.1, epsilon=0.2, seed=5)
    run = write_run(tmp_path / "run", df, config=merged_config(
        human={"epsilon": 0.2, "kappa": 0.1, "delay": 2}, learner={"gamma": 0.9}))
    rep = check(run)
    assert rep.gamma == 0.9 and rep.epsilon == 0.2 and rep.kappa == 0.1 and rep.delay == 2
    assert any("delay" in n for n in rep.notes)
    d = json.loads(json.dumps(rep.to_dict(), allow_nan=False))
    assert d["note"] == NOTE and "discounted" in d["note"]
    for w in ("discounted", "uniform"):
        for f in FIELDS:
            assert f in d[w], (w, f)
        for f in ("S", "psi", "bound_params"):
            assert set(d[w][f]) == {"value", "low", "high"}
    # explicit arguments override the config
    assert check(run, gamma=0.5, epsilon=0.0, kappa=0.0).discounted.bound_params.value == 0.0
    frame = reports_frame([rep, check(run, gamma=0.5)])
    assert list(frame["gamma"]) == [0.9, 0.5]
    assert "discounted_S_low" in frame.columns and "uniform_holds_measured" in frame.columns


def test_incomplete_last_episode_is_dropped():
    df = frame_from_arrays([5, 5, 3], np.zeros(13), np.ones(13), np.zeros(13), last_complete=False)
    rep = check(df, gamma=0.9)
    assert rep.dropped_incomplete_episode and rep.n_episodes == 2 and rep.n_steps == 10
    kept = check(df, gamma=0.9, incomplete="keep")
    assert kept.n_episodes == 3 and not kept.dropped_incomplete_episode


def test_single_episode_has_no_interval():
    df = frame_from_arrays([10], np.zeros(10), np.ones(10), np.zeros(10))
    rep = check(df, gamma=0.9, epsilon=0.0, kappa=1.0)
    assert rep.n_episodes == 1
    assert math.isnan(rep.discounted.S.low)
    assert rep.discounted.holds_params is None
    assert rep.discounted.holds_measured is True
    assert rep.to_dict()["discounted"]["S"]["low"] is None


def test_non_simulated_human_has_no_params_bound(tmp_path):
    df = simulate_human(n_episodes=10, horizon=10, p_violate=0.3, seed=0)
    run = write_run(tmp_path / "kb", df, config=merged_config(human={"kind": "keyboard"}))
    rep = check(run)
    assert rep.epsilon is None and rep.discounted.holds_params is None
    assert math.isnan(rep.discounted.bound_params.value)
    assert check(run, epsilon=0.1, kappa=0.1).discounted.holds_params is not None


def test_params_rule_uses_intervals_where_the_bound_is_tight():
    """kappa = 0 and episodes much longer than 1/(1-gamma): E[S] is within 1e-5 of the params bound.

    The point estimates then exceed the bound on about half the seeds, by chance alone; the interval
    rule must pass a correct human on every one of them.
    """
    point_fails = 0
    for seed in range(16):
        df = simulate_human(n_episodes=60, horizon=80, p_violate=0.5, delay=0, kappa=0.0, epsilon=0.3,
                            seed=seed)
        d = check(df, gamma=0.8, epsilon=0.3, kappa=0.0, n_resamples=500).discounted
        point_fails += d.lhs.value > d.bound_params.value
        assert d.holds_params is True, seed
    assert point_fails >= 3
