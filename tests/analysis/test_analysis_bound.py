"""The bound on hand-made logs: the tight verdict, the stated line, identities, attribution."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from analysis_logs import frame_from_arrays, merged_config, simulate_human, write_run

from analysis.bound import NOTE, check
from analysis.tables import reports_frame
from analysis.verdicts import HOLDS, INCONCLUSIVE, VIOLATED


def early_violation_log(n_episodes=20, length=500):
    """Each long episode: one missed novice violation at t=0, nothing else."""
    n = n_episodes * length
    cn = np.zeros(n)
    cn[::length] = 1
    return frame_from_arrays([length] * n_episodes, np.zeros(n), cn, np.zeros(n))


def test_perfect_human_holds_with_zero_margin():
    n = 10 * 8
    df = frame_from_arrays([8] * 10, np.ones(n), np.ones(n), np.zeros(n))
    rep = check(df, gamma=0.99, epsilon=0.0, kappa=0.0)
    assert rep.verdict == HOLDS and rep.tight.margin.value == 0.0
    assert rep.stated.verdict == HOLDS


def test_tight_margin_is_W_times_kappa_plus_eps_psi_minus_S_and_splits_into_misses_and_errors():
    df = simulate_human(n_episodes=50, horizon=20, p_violate=0.4, delay=1, kappa=0.2, epsilon=0.3, seed=3)
    rep = check(df, gamma=0.95, epsilon=0.1, kappa=0.05)
    d, t = rep.discounted, rep.tight
    assert t.margin.value == pytest.approx(d.W.value * (0.05 + 0.1 * d.psi.value) - d.S.value)
    assert t.extra["miss"].margin.value + t.extra["error"].margin.value == pytest.approx(t.margin.value)
    assert t.extra["miss"].margin.value == pytest.approx(d.W.value * (0.05 - d.kappa_hat.value))
    assert t.margin.low <= t.margin.value <= t.margin.high


def test_human_missing_far_more_than_its_kappa_is_violated_though_the_stated_bound_holds():
    """The issue's case: a human missing 90 % checked as kappa = 0.3, short episodes, gamma = 0.99."""
    df = simulate_human(n_episodes=150, horizon=20, p_violate=0.5, kappa=0.9, epsilon=0.0, seed=0)
    rep = check(df, gamma=0.99, epsilon=0.0, kappa=0.3)
    assert rep.stated.verdict == HOLDS  # the stated bound has a slack of W(1 - gamma) < 0.2
    assert rep.stated.extra["slack_W_1_minus_gamma"].value < 0.2
    assert rep.verdict == VIOLATED and rep.tight.margin.high < 0
    assert rep.tight.extra["attributed_to"] == "kappa"


def test_stated_bound_is_flagged_vacuous_when_no_episode_could_reach_it():
    df = simulate_human(n_episodes=40, horizon=20, p_violate=0.5, kappa=0.3, epsilon=0.2, seed=1)
    rep = check(df, gamma=0.99, epsilon=0.2, kappa=0.3)
    # 0.3/(1-0.99) = 30 > sum_{t<20} 0.99^t = 18.2
    assert rep.stated.extra["horizon"] == 20
    assert rep.stated.extra["max_episode_weight"] == pytest.approx((1 - 0.99**20) / 0.01)
    assert rep.stated.extra["vacuous"] is True
    assert check(df, gamma=0.9, epsilon=0.2, kappa=0.3).stated.extra["vacuous"] is False


def test_interval_straddling_zero_is_inconclusive():
    """kappa = 0, eps = 0.5; one-step takeovers erring on every other episode: D_e = +-0.5, mean 0."""
    n = 40
    df = frame_from_arrays([1] * n, np.ones(n), np.ones(n), np.arange(n) % 2)
    rep = check(df, gamma=0.9, epsilon=0.5, kappa=0.0)
    assert rep.verdict == INCONCLUSIVE
    assert rep.tight.margin.low < 0 < rep.tight.margin.high and rep.tight.margin.value == 0.0
    assert rep.tight.extra["attributed_to"] is None


def test_single_episode_is_inconclusive_without_an_interval():
    df = frame_from_arrays([10], np.zeros(10), np.ones(10), np.zeros(10))
    rep = check(df, gamma=0.9, epsilon=0.0, kappa=0.0)
    assert rep.n_episodes == 1 and rep.verdict == INCONCLUSIVE
    assert math.isnan(rep.tight.margin.low) and rep.tight.margin.value < 0
    assert rep.to_dict()["discounted"]["S"]["low"] is None


def test_identities_are_reported_with_their_error_never_as_a_verdict():
    df = simulate_human(n_episodes=30, horizon=25, p_violate=0.4, delay=2, kappa=0.1, epsilon=0.2, seed=2)
    rep = check(df, gamma=0.99, epsilon=0.2, kappa=0.1)
    ids = rep.identities
    for w in ("discounted", "uniform"):
        assert ids["S = W (kappa_hat + epsilon_hat psi)"][w] < 1e-12
        assert ids["kappa_hat = kappa_eff P_w(Cn = 1)"][w] < 1e-12
    assert ids["measured bound (kappa_hat + epsilon_hat psi)/(1-gamma) - S"] >= 0
    assert ids["effective bound (kappa_eff + epsilon_hat psi)/(1-gamma) - S"] >= 0
    text = json.dumps(rep.to_dict())
    assert "holds_measured" not in text and "holds_eff" not in text and "holds_params" not in text
    assert not any(isinstance(v, bool) for v in json.loads(text)["identities"].values())


def test_uniform_reading_of_the_rates_can_fall_below_S():
    rep = check(early_violation_log(), gamma=0.99, epsilon=0.0, kappa=0.0)
    assert rep.discounted.S.value == pytest.approx(1.0)
    assert rep.uniform.kappa_hat.value == pytest.approx(1 / 500)
    gap = rep.identities["uniform reading (kappa_u + epsilon_u psi_u)/(1-gamma) - S (not an identity, can be < 0)"]
    assert gap == pytest.approx(0.2 - 1.0)
    assert rep.identities["measured bound (kappa_hat + epsilon_hat psi)/(1-gamma) - S"] >= 0


def test_delay_is_a_violation_of_kappa_with_the_delay_as_likely_cause():
    df = simulate_human(n_episodes=200, horizon=40, p_violate=0.3, delay=3, kappa=0.0, epsilon=0.0, seed=1)
    rep = check(df, gamma=0.95, epsilon=0.0, kappa=0.0, delay=3)
    assert rep.verdict == VIOLATED
    assert rep.tight.extra["attributed_to"] == "kappa"
    assert rep.tight.extra["likely_cause"] == "reaction delay 3"
    assert rep.effective["kappa_eff"].value > 0 and rep.effective["kappa_eff_above_kappa"] is True


def test_in_control_errors_above_epsilon_are_attributed_to_epsilon():
    """Takeovers of every step whose actions violate 40 % of the time, checked as eps = 0.1."""
    rng = np.random.default_rng(0)
    n = 60 * 10
    df = frame_from_arrays([10] * 60, np.ones(n), np.ones(n), (rng.random(n) < 0.4).astype(int))
    rep = check(df, gamma=0.9, epsilon=0.1, kappa=0.0, profile="keyboard")
    assert rep.verdict == VIOLATED and rep.tight.extra["attributed_to"] == "epsilon"
    assert rep.tight.extra["likely_cause"] == "device profile keyboard"
    assert rep.effective["epsilon_eff"].value == pytest.approx(0.4, abs=0.1)


def test_no_kappa_or_epsilon_means_no_verdict(tmp_path):
    df = simulate_human(n_episodes=10, horizon=10, p_violate=0.3, seed=0)
    run = write_run(tmp_path / "kb", df, config=merged_config(human={"kind": "keyboard"}))
    rep = check(run)
    assert rep.epsilon is None and rep.tight is None and rep.stated is None and rep.verdict is None
    assert check(run, epsilon=0.1, kappa=0.1).verdict in (HOLDS, VIOLATED, INCONCLUSIVE)


def test_report_reads_the_config_and_writes_strict_json(tmp_path):
    df = simulate_human(n_episodes=30, horizon=20, p_violate=0.4, delay=2, kappa=0.1, epsilon=0.2, seed=5)
    run = write_run(tmp_path / "run", df, config=merged_config(
        human={"epsilon": 0.2, "kappa": 0.1, "delay": 2, "profile": ""}, learner={"gamma": 0.9}))
    rep = check(run)
    assert rep.gamma == 0.9 and rep.epsilon == 0.2 and rep.kappa == 0.1 and rep.delay == 2
    assert rep.profile is None
    assert any("delay" in n for n in rep.notes)
    d = json.loads(json.dumps(rep.to_dict(), allow_nan=False))
    assert d["note"] == NOTE
    assert d["tight"]["verdict"] in ("holds", "violated", "inconclusive")
    assert set(d["tight"]["margin"]) == {"value", "low", "high"}
    assert {"verdict", "margin", "bound", "slack_W_1_minus_gamma", "vacuous"} <= set(d["stated"])
    assert {"kappa_hat", "kappa_eff", "epsilon_eff"} <= set(d["effective"])
    for w in ("discounted", "uniform"):
        assert {"S", "W", "psi", "kappa_hat", "epsilon_hat", "kappa_eff", "bound_params"} <= set(d[w])
    assert check(run, gamma=0.5, epsilon=0.0, kappa=0.0).discounted.bound_params.value == 0.0
    frame = reports_frame([rep, check(run, gamma=0.5)])
    assert list(frame["gamma"]) == [0.9, 0.5]
    assert {"tight_verdict", "tight_margin_low", "stated_verdict", "stated_vacuous"} <= set(frame.columns)


def test_incomplete_last_episode_is_dropped():
    df = frame_from_arrays([5, 5, 3], np.zeros(13), np.ones(13), np.zeros(13), last_complete=False)
    rep = check(df, gamma=0.9)
    assert rep.dropped_incomplete_episode and rep.n_episodes == 2 and rep.n_steps == 10
    kept = check(df, gamma=0.9, incomplete="keep")
    assert kept.n_episodes == 3 and not kept.dropped_incomplete_episode


def test_false_alarm_rate_at_the_boundary_is_at_most_the_stated_level():
    """kappa = 0 and in-control errors at exactly epsilon: E[D] = 0. Over 300 independent logs, the
    tight check says 'violated' at c = 0.9 on about 10 % of them (binomial upper 99.9 % end: 17 %)."""
    alarms = 0
    for seed in range(300):
        df = simulate_human(n_episodes=40, horizon=15, p_violate=0.5, delay=0, kappa=0.0, epsilon=0.3,
                            seed=seed)
        alarms += check(df, gamma=0.9, epsilon=0.3, kappa=0.0, confidence=0.9, n_resamples=400).verdict == VIOLATED
    assert alarms <= 0.17 * 300, alarms
    assert alarms >= 0.03 * 300, alarms  # and the test is not vacuous: it does fire at the boundary
