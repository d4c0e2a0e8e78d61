"""The bound on hand-made logs: the tight verdict, the stated line, the conditional rates, identities,
attribution, and the verdicts' error rates against Monte Carlo truth at small episode counts."""

from __future__ import annotations

import inspect
import json
import math

import numpy as np
import pytest
from scipy import stats

from analysis.betting import BettingSequence, sequence
from analysis.bound import NO_RECORD, NOTE, RECORDED, check
from analysis.conditional import clopper_pearson, conditional_verdicts, indicators
from analysis.estimators import episode_sums
from analysis.tables import reports_frame
from analysis.verdicts import HOLDS, INCONCLUSIVE, SIDE, VIOLATED, decide, episode_values, horizon_weight, ranges
from tests.analysis.analysis_logs import frame_from_arrays, merged_config, simulate_human, write_run


def early_violation_log(n_episodes=20, length=500):
    """Each long episode: one missed novice violation at t=0, nothing else."""
    n = n_episodes * length
    cn = np.zeros(n)
    cn[::length] = 1
    return frame_from_arrays([length] * n_episodes, np.zeros(n), cn, np.zeros(n))


def test_perfect_human_at_kappa_and_epsilon_0_is_inconclusive_no_log_certifies_never():
    """D >= 0 when kappa = eps = 0: "E[D] <= 0" means no episode ever violates, which N episodes can't show."""
    n = 10 * 8
    df = frame_from_arrays([8] * 10, np.ones(n), np.ones(n), np.zeros(n))
    rep = check(df, gamma=0.99, epsilon=0.0, kappa=0.0)
    assert rep.verdict == INCONCLUSIVE and rep.tight.margin.value == 0.0
    assert rep.tight.margin.low < 0 and rep.tight.margin.high == 0.0
    assert rep.conditional["epsilon_in_control"].verdict == INCONCLUSIVE


def test_one_missed_violation_refutes_kappa_and_epsilon_0_at_the_first_episode():
    df = frame_from_arrays([10, 10], np.zeros(20), np.r_[np.zeros(9), 1, np.zeros(10)], np.zeros(20))
    rep = check(df, gamma=0.9, epsilon=0.0, kappa=0.0)
    assert rep.verdict == VIOLATED and rep.tight.decided_at == 1
    assert rep.conditional["kappa_conditional"].verdict == VIOLATED
    assert rep.conditional["kappa_conditional"].decided_at == 1


def test_tight_margin_is_W_times_kappa_plus_eps_psi_minus_S_and_splits_into_misses_and_errors():
    df = simulate_human(n_episodes=50, horizon=20, p_violate=0.4, delay=1, kappa=0.2, epsilon=0.3, seed=3)
    rep = check(df, gamma=0.95, epsilon=0.1, kappa=0.05)
    d, t = rep.discounted, rep.tight
    assert t.margin.value == pytest.approx(d.W.value * (0.05 + 0.1 * d.psi.value) - d.S.value)
    assert t.extra["miss"].margin.value + t.extra["error"].margin.value == pytest.approx(t.margin.value)
    assert t.extra["miss"].margin.value == pytest.approx(d.W.value * (0.05 - d.kappa_hat.value))


def test_human_missing_far_more_than_its_kappa_is_violated_though_the_stated_bound_holds():
    """The issue's case: a human missing 90 % checked as kappa = 0.3, short episodes, gamma = 0.99."""
    df = simulate_human(n_episodes=150, horizon=20, p_violate=0.5, kappa=0.9, epsilon=0.0, seed=0)
    rep = check(df, gamma=0.99, epsilon=0.0, kappa=0.3)
    assert rep.stated.verdict == HOLDS  # the stated bound has a slack of W(1 - gamma) < 0.2
    assert rep.stated.extra["slack_W_1_minus_gamma"] < 0.2 and rep.stated.extra["vacuous"] is True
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


def test_single_episode_is_inconclusive_and_its_estimates_have_no_interval():
    df = frame_from_arrays([10], np.zeros(10), np.ones(10), np.zeros(10))
    rep = check(df, gamma=0.9, epsilon=0.1, kappa=0.2)
    assert rep.n_episodes == 1 and rep.verdict == INCONCLUSIVE and rep.tight.margin.value < 0
    assert rep.tight.margin.low < rep.tight.margin.value < rep.tight.margin.high
    assert math.isnan(rep.discounted.S.low) and rep.to_dict()["discounted"]["S"]["low"] is None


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


def test_an_episode_a_stop_cut_mid_log_is_dropped_as_the_monitor_never_saw_it():
    df = frame_from_arrays([5, 4, 5, 3], np.zeros(17), np.ones(17), np.zeros(17), last_complete=False)
    df.loc[8, "truncated"] = 0  # episode 1 ends without terminated or truncated: a stop cut it
    df.loc[8, "terminated"] = 0
    rep = check(df, gamma=0.9, kappa=0.1, epsilon=0.1)
    assert rep.n_episodes == 2 and rep.n_steps == 10 and rep.dropped_incomplete_episode
    assert any("episode(s) 1 were cut by a stop" in n for n in rep.notes)
    assert check(df, gamma=0.9, incomplete="keep").n_episodes == 4


def _boundary_logs(n_logs, n_episodes, kappa=0.0, epsilon=0.3, p_violate=0.5, horizon=15, seed=0):
    """Honest delay-0 humans: each violating proposal missed with probability kappa exactly, each action in
    control erring with probability epsilon exactly. At kappa = 0, E[D] = 0: the tight check's boundary."""
    return [simulate_human(n_episodes=n_episodes, horizon=horizon, p_violate=p_violate, kappa=kappa, epsilon=epsilon,
                           seed=seed + i) for i in range(n_logs)]


def _first_verdicts(df, kappa, epsilon, gamma, confidence, horizon):
    """The verdicts check() reaches, and the episode each was reached at, without computing intervals:
    the same per-episode values, ranges and sequences, fed whole."""
    values = episode_values(episode_sums(df, gamma=gamma, weighting="discounted"), kappa, epsilon)
    r = ranges(kappa, epsilon, gamma, horizon_weight(gamma, horizon))
    seq = BettingSequence(lo=r["tight"][0], hi=r["tight"][1], theta0=0.0, alpha=1 - confidence)
    seq.extend(values["tight"])
    return decide(seq), seq.decided_at


def test_false_alarms_of_the_tight_check_stay_under_alpha_at_2_3_5_and_10_episodes():
    """Issue #35: the bootstrap said 'violated' to 17 % of honest boundary humans at 2 episodes. Here, at
    confidence 0.9, over 400 logs the check on the first N episodes is violated at most alpha = 0.1 of the
    time (99.9 % binomial bound) at every N; the verdict at N is the anytime one reached by N, so the same
    numbers hold for a monitor that looks after every episode and stops at the first alarm."""
    limit = stats.binom.ppf(0.999, 400, 0.1)
    alarms = dict.fromkeys((2, 3, 5, 10), 0)
    for k, df in enumerate(_boundary_logs(400, 10, seed=1000)):
        verdict, at = _first_verdicts(df, 0.0, 0.3, 0.9, 0.9, 15)
        for n in alarms:
            alarms[n] += verdict == VIOLATED and at <= n
        if k < 4:  # check() on the first N episodes says the same
            for n in (2, 5, 10):
                small = check(df[df.episode < n], gamma=0.9, epsilon=0.3, kappa=0.0, confidence=0.9, n_resamples=1)
                assert small.verdict == (verdict if at is not None and at <= n else INCONCLUSIVE)
                assert small.tight.decided_at == (at if at is not None and at <= n else None)
    assert all(a <= limit for a in alarms.values()), alarms


def test_conditional_rates_hold_their_level_for_honest_humans():
    """Delay-0 humans draw every miss with probability kappa and every error in control with epsilon: the
    per-step tests reject at most alpha = 0.1 of the time over 400 logs of 5 episodes (99.9 % bound)."""
    limit = stats.binom.ppf(0.999, 400, 0.1)
    alarms = {"kappa_conditional": 0, "epsilon_in_control": 0}
    for k, df in enumerate(_boundary_logs(400, 5, kappa=0.3, epsilon=0.2, seed=5000)):
        for name, (x, _) in indicators(df).items():
            seq = BettingSequence(lo=0.0, hi=1.0, theta0={"kappa_conditional": 0.3}.get(name, 0.2), alpha=0.1,
                                  binary=True)
            seq.extend(x)
            alarms[name] += decide(seq) == VIOLATED
            if k < 3:
                assert conditional_verdicts(df, kappa=0.3, epsilon=0.2, confidence=0.9)[name].verdict == decide(seq)
    assert all(a <= limit for a in alarms.values()), alarms


def test_margins_are_the_one_sided_bounds_at_the_confidence_on_the_stated_range():
    df = simulate_human(n_episodes=30, horizon=20, p_violate=0.4, kappa=0.1, epsilon=0.2, seed=8)
    rep = check(df, gamma=0.95, epsilon=0.2, kappa=0.1, confidence=0.95)
    g = (1 - 0.95**20) / (1 - 0.95)
    assert rep.horizon == 20 and horizon_weight(0.95, 20) == pytest.approx(g)
    assert rep.tight.extra["range"] == pytest.approx([-(0.1 + 0.2) * g, (1 - 0.1) * g])
    assert rep.tight.extra["miss"].extra["range"] == pytest.approx([-0.1 * g, 0.9 * g])
    assert rep.tight.extra["error"].extra["range"] == pytest.approx([-0.2 * g, 0.8 * g])
    d = episode_values(episode_sums(df, gamma=0.95, weighting="discounted"), 0.1, 0.2)["tight"]
    seq = sequence(d, lo=-0.3 * g, hi=0.9 * g, theta0=0.0, alpha=0.05)  # alpha = 1 - c per side, not (1 - c)/2
    assert (rep.tight.margin.low, rep.tight.margin.high) == pytest.approx((-seq.upper, -seq.lower))
    assert rep.tight.margin.value == pytest.approx(-d.mean())
    assert rep.tight.extra["side"] == SIDE and "one-sided" in SIDE
    out = rep.to_dict()
    assert out["tight"]["side"] == SIDE and "one-sided" in out["intervals"]["verdict margins and conditional rates"]
    assert "two-sided" in out["intervals"]["estimates (discounted, uniform, effective)"]


def test_check_defaults_to_confidence_0_99():
    assert inspect.signature(check).parameters["confidence"].default == 0.99
    df = simulate_human(n_episodes=12, horizon=10, p_violate=0.4, kappa=0.1, epsilon=0.1, seed=3)
    rep = check(df, gamma=0.9, epsilon=0.1, kappa=0.1)
    assert rep.confidence == 0.99 and rep.tight.confidence == 0.99
    assert rep.conditional["kappa_conditional"].confidence == 0.99


def test_stated_margin_is_kappa_plus_epsilon_psi_over_1_minus_gamma_minus_S():
    df = simulate_human(n_episodes=40, horizon=20, p_violate=0.5, kappa=0.05, epsilon=0.3, seed=4)
    rep = check(df, gamma=0.9, epsilon=0.3, kappa=0.05)
    d = rep.discounted
    assert 0 < d.psi.value < 1
    assert rep.stated.margin.value == pytest.approx((0.05 + 0.3 * d.psi.value) / (1 - 0.9) - d.S.value, rel=1e-12)
    assert rep.stated.extra["bound"] == pytest.approx((0.05 + 0.3 * d.psi.value) / 0.1, rel=1e-12)
    # its ends: kappa/(1-g) + eps sum g^t I - sum g^t C below it, (kappa + eps)/(1-g) - S above it
    v = episode_values(episode_sums(df, gamma=0.9, weighting="discounted"), 0.05, 0.3)
    r = ranges(0.05, 0.3, 0.9, horizon_weight(0.9, 20))
    assert rep.stated.margin.low == pytest.approx(sequence(v["stated_low"], lo=r["stated_low"][0],
                                                           hi=r["stated_low"][1], theta0=0.0, alpha=0.01).lower)
    assert v["stated_low"].mean() <= rep.stated.margin.value <= v["stated_high"].mean()


def test_horizon_is_given_or_the_time_limit_of_truncated_episodes_or_none():
    df = simulate_human(n_episodes=10, horizon=12, p_violate=0.3, seed=1)  # every episode truncated at 12
    assert check(df, gamma=0.9).horizon == 12
    assert check(df, gamma=0.9, horizon=30).horizon_source == "given"
    ended = df.assign(truncated=0, terminated=df["truncated"])
    rep = check(ended, gamma=0.9, kappa=0.1, epsilon=0.1)
    assert rep.horizon is None and rep.tight.extra["range"][1] == pytest.approx(0.9 / (1 - 0.9))
    with pytest.raises(ValueError, match="horizon 5 is shorter than an episode"):
        check(df, gamma=0.9, horizon=5)
    with pytest.raises(ValueError, match="positive integer"):
        check(df, gamma=0.9, horizon=0)


def test_a_run_gives_the_time_limit_it_records_as_horizon_and_an_old_run_says_it_records_none(tmp_path):
    """Issue #35: a run records its task's time limit (summary.json max_episode_steps); check() and so
    `pvp-hitl bound` and the sweep report test with it. Here no episode reaches the limit, so the log alone
    cannot tell it, and an old run (no record) falls back to G = 1/(1 - gamma), saying why."""
    df = simulate_human(n_episodes=12, horizon=12, p_violate=0.3, seed=1)
    df = df.assign(truncated=0, terminated=df["truncated"])  # ended before the time limit
    cfg = merged_config(human={"kind": "simulated", "epsilon": 0.1, "kappa": 0.1}, learner={"gamma": 0.9})
    new = check(write_run(tmp_path / "new", df, config=cfg, summary={"total_steps": len(df), "max_episode_steps": 20}))
    assert new.horizon == 20 and new.horizon_source == RECORDED and new.run["max_episode_steps"] == 20
    assert new.tight.extra["range"][1] == pytest.approx(0.9 * horizon_weight(0.9, 20))
    old = check(write_run(tmp_path / "old", df, config=cfg, summary={"total_steps": len(df)}))
    assert old.horizon is None and old.horizon_source.endswith(NO_RECORD)
    assert old.tight.extra["range"][1] == pytest.approx(0.9 / (1 - 0.9))
    assert check(tmp_path / "new", horizon=30).horizon_source == "given"
    write_run(tmp_path / "short", df, config=cfg, summary={"total_steps": len(df), "max_episode_steps": 5})
    with pytest.raises(ValueError, match=r"horizon 5 is shorter than an episode .*summary.json max_episode_steps"):
        check(tmp_path / "short")


def test_the_joint_form_passes_a_human_the_conditional_rate_refutes():
    """Issue #35: a human missing 90 % checked as kappa = 0.3 with a novice that rarely violates: the joint
    rate 0.9 * P(Cn = 1) is below 0.3, so D.2 holds; the conditional rate is violated, and the report says so."""
    df = simulate_human(n_episodes=40, horizon=20, p_violate=0.15, kappa=0.9, epsilon=0.0, seed=6)
    rep = check(df, gamma=0.95, epsilon=0.0, kappa=0.3, horizon=20)
    assert rep.effective["kappa_hat"].value < 0.3 < rep.effective["kappa_eff"].value
    assert rep.verdict != VIOLATED and rep.tight.extra["miss"].verdict != VIOLATED
    cond = rep.conditional["kappa_conditional"]
    assert cond.verdict == VIOLATED and cond.extra["rate"].low > 0.3 and cond.margin.high < 0
    assert list(rep.failed) == ["kappa_conditional"] and "P(I = 0 | Cn = 1) <= kappa" in rep.failed["kappa_conditional"]


def test_the_report_names_each_assumption_that_failed():
    delayed = simulate_human(n_episodes=100, horizon=30, p_violate=0.3, delay=2, kappa=0.0, epsilon=0.1, seed=2)
    rep = check(delayed, gamma=0.95, epsilon=0.1, kappa=0.0, delay=2)
    assert {"tight", "miss", "kappa_conditional"} <= set(rep.failed) and "error" not in rep.failed
    rng = np.random.default_rng(0)
    n = 60 * 10
    erring = frame_from_arrays([10] * 60, np.ones(n), np.ones(n), (rng.random(n) < 0.4).astype(int))
    rep = check(erring, gamma=0.9, epsilon=0.1, kappa=0.0)
    assert set(rep.failed) == {"tight", "error", "epsilon_in_control", "stated"}  # S = 2.6 > eps/(1-gamma) = 1
    assert json.loads(json.dumps(rep.to_dict()))["failed"] == rep.failed


def test_clopper_pearson_beside_each_rate_is_scipys_exact_interval_at_1_minus_2_alpha():
    df = simulate_human(n_episodes=20, horizon=20, p_violate=0.5, kappa=0.3, epsilon=0.2, seed=9)
    rep = check(df, gamma=0.9, epsilon=0.2, kappa=0.3, confidence=0.95)
    v = rep.conditional["kappa_conditional"]
    k = int(((1 - df.intervene) * df.violation_novice).sum())
    n = int(df.violation_novice.sum())
    assert v.extra["n_steps"] == n and v.extra["rate"].value == pytest.approx(k / n)
    ci = stats.binomtest(k, n).proportion_ci(confidence_level=0.9, method="exact")
    assert v.extra["clopper_pearson"] == pytest.approx([ci.low, ci.high])
    assert all(math.isnan(e) for e in clopper_pearson(0, 0, 0.95))  # no step, no interval
