"""The anytime-valid monitor: the same verdicts as check() after the same episodes, valid under optional
stopping, and a stop signal for a human who breaks its parameters."""

from __future__ import annotations

import pytest
from scipy import stats

from analysis.bound import check
from analysis.monitor import BoundMonitor
from analysis.verdicts import INCONCLUSIVE, VIOLATED
from tests.analysis.analysis_logs import simulate_human


def _feed(monitor, df):
    """Episode by episode; returns the tight verdict after each."""
    return [monitor.update(g) for _, g in df.groupby("episode", sort=False)]


def test_monitor_after_each_episode_says_what_check_says_on_those_episodes():
    df = simulate_human(n_episodes=40, horizon=20, p_violate=0.4, delay=1, kappa=0.1, epsilon=0.1, seed=3)
    monitor = BoundMonitor(gamma=0.95, kappa=0.1, epsilon=0.1, horizon=20)
    seen = _feed(monitor, df)
    rep = check(df, gamma=0.95, kappa=0.1, epsilon=0.1, horizon=20, n_resamples=1)
    assert monitor.episodes == 40 and seen[-1] == rep.verdict == VIOLATED
    at = rep.tight.decided_at
    assert all(v == INCONCLUSIVE for v in seen[: at - 1]) and all(v == VIOLATED for v in seen[at - 1:])
    expected = {"tight": rep.tight, "miss": rep.tight.extra["miss"], "error": rep.tight.extra["error"],
                **rep.conditional}
    assert monitor.verdicts == {k: v.verdict for k, v in expected.items()}
    assert monitor.decided_at == {k: v.decided_at for k, v in expected.items()}
    report = monitor.report()
    for k, v in expected.items():
        assert (report[k].margin.low, report[k].margin.high) == pytest.approx((v.margin.low, v.margin.high)), k
    prefix = check(df[df.episode < 10], gamma=0.95, kappa=0.1, epsilon=0.1, horizon=20, n_resamples=1)
    assert prefix.verdict == seen[9]


def test_looking_after_every_episode_and_stopping_at_an_alarm_stays_under_alpha():
    """Honest boundary humans (kappa = 0, delay 0): 100 logs watched for 6 episodes each, stopped at the
    first 'violated' of any test: at most alpha = 0.1 per test (99.9 % binomial bound)."""
    limit = stats.binom.ppf(0.999, 100, 0.1)
    stopped = dict.fromkeys(("tight", "miss", "error", "kappa_conditional", "epsilon_in_control"), 0)
    for seed in range(100):
        df = simulate_human(n_episodes=6, horizon=12, p_violate=0.5, kappa=0.0, epsilon=0.3, seed=7000 + seed)
        monitor = BoundMonitor(gamma=0.9, kappa=0.0, epsilon=0.3, horizon=12, confidence=0.9)
        _feed(monitor, df)
        for k, v in monitor.verdicts.items():
            stopped[k] += v == VIOLATED
    assert all(s <= limit for s in stopped.values()), stopped


def test_a_delayed_human_is_flagged_and_the_loop_can_stop():
    df = simulate_human(n_episodes=60, horizon=30, p_violate=0.3, delay=2, kappa=0.0, epsilon=0.1, seed=1)
    monitor = BoundMonitor(gamma=0.99, kappa=0.0, epsilon=0.1, horizon=30)
    for _, g in df.groupby("episode"):
        if monitor.update(g.to_dict("records")) == VIOLATED:
            break
    assert monitor.violated and monitor.episodes < 60
    assert monitor.decided_at["kappa_conditional"] is not None
    assert monitor.to_dict()["verdicts"]["tight"] == VIOLATED


def test_monitor_refuses_rows_it_cannot_test():
    df = simulate_human(n_episodes=2, horizon=10, p_violate=0.3, seed=0)
    monitor = BoundMonitor(gamma=0.9, kappa=0.1, epsilon=0.1, horizon=5)
    with pytest.raises(ValueError, match="more than the horizon 5"):
        monitor.update(df)
    with pytest.raises(ValueError, match="lack the column"):
        monitor.update(df.drop(columns=["violation_human"]))
    with pytest.raises(ValueError, match="horizon"):
        BoundMonitor(gamma=0.9, kappa=0.1, epsilon=0.1, horizon=0)
    assert monitor.update(df.iloc[:0]) == INCONCLUSIVE and monitor.episodes == 0
