"""The estimators: an independent row-by-row oracle, the exact identity, the discounted bound."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from analysis.bound import check
from analysis.estimators import (
    WEIGHTINGS,
    bootstrap_ratios,
    episode_sums,
    estimate,
    point_estimates,
    resample_counts,
)
from tests.analysis.analysis_logs import frame_from_arrays, step_logs

gammas = st.floats(min_value=0.05, max_value=0.999)


def naive(df, gamma, weighting):
    """Row-by-row reference implementation of the definitions in docs/design.md ("The bound")."""
    per_ep: dict[int, list[float]] = {}
    tot = dict(w=0.0, wi=0.0, miss=0.0, wich=0.0, wcn=0.0)
    for row in df.itertuples():
        w = gamma**row.t if weighting == "discounted" else 1.0
        i, cn, ch = row.intervene, row.violation_novice, row.violation_human
        c = (1 - i) * cn + i * ch
        acc = per_ep.setdefault(row.episode, [0.0, 0.0])
        acc[0] += w * c
        acc[1] += w
        tot["w"] += w
        tot["wi"] += w * i
        tot["miss"] += w * (1 - i) * cn
        tot["wich"] += w * i * ch
        tot["wcn"] += w * cn
    n = len(per_ep)
    return {
        "S": sum(v[0] for v in per_ep.values()) / n,
        "W": sum(v[1] for v in per_ep.values()) / n,
        "psi": tot["wi"] / tot["w"],
        "kappa_hat": tot["miss"] / tot["w"],
        "epsilon_hat": tot["wich"] / tot["wi"] if tot["wi"] > 0 else math.nan,
        "kappa_eff": tot["miss"] / tot["wcn"] if tot["wcn"] > 0 else math.nan,
    }


@settings(max_examples=60, deadline=None, derandomize=True)
@given(df=step_logs(), gamma=gammas)
def test_estimators_match_row_by_row_definitions(df, gamma):
    for weighting in WEIGHTINGS:
        got = point_estimates(df, gamma=gamma, weighting=weighting)
        want = naive(df, gamma, weighting)
        for key, value in want.items():
            if math.isnan(value):
                assert math.isnan(got[key]), key
            else:
                assert got[key] == pytest.approx(value, rel=1e-9, abs=1e-12), (weighting, key)


@settings(max_examples=100, deadline=None, derandomize=True)
@given(df=step_logs(max_episodes=8, max_length=60), gamma=gammas)
def test_identity_S_equals_W_times_rates(df, gamma):
    for weighting in WEIGHTINGS:
        e = point_estimates(df, gamma=gamma, weighting=weighting)
        eps_psi = 0.0 if e["psi"] == 0 else e["epsilon_hat"] * e["psi"]
        assert e["S"] == pytest.approx(e["W"] * (e["kappa_hat"] + eps_psi), rel=1e-9, abs=1e-300)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(df=step_logs(max_episodes=8, max_length=60), gamma=gammas)
def test_discounted_measured_bound_holds_on_every_log(df, gamma):
    rep = check(df, gamma=gamma, n_resamples=50, incomplete="keep")
    d = rep.discounted
    eps_psi = 0.0 if d.psi.value == 0 else d.epsilon_hat.value * d.psi.value
    assert d.S.value <= (d.kappa_hat.value + eps_psi) / (1 - gamma) * (1 + 1e-12)
    assert d.W.value <= 1 / (1 - gamma)
    assert rep.identities["measured bound (kappa_hat + epsilon_hat psi)/(1-gamma) - S"] >= -1e-9
    # the report's own identity check, under both weightings
    assert rep.discounted.identity_error < 1e-9
    assert rep.uniform.identity_error < 1e-9
    # uniform: S is the mean episode count of violations, W the mean episode length
    lengths = df.groupby("episode").size()
    assert rep.uniform.W.value == pytest.approx(lengths.mean())
    assert rep.uniform.S.value == pytest.approx(df.groupby("episode")["violation_behavior"].sum().mean())


@settings(max_examples=30, deadline=None, derandomize=True)
@given(df=step_logs(max_episodes=10, max_length=30), gamma=gammas,
       interval=st.sampled_from(["bootstrap", "binomial"]))
def test_intervals_contain_the_point_value(df, gamma, interval):
    est = estimate(df, gamma=gamma, weighting="discounted", n_resamples=100, interval=interval)
    for name, e in est.items():
        if math.isfinite(e.value) and math.isfinite(e.low):
            assert e.low <= e.value <= e.high, name


def test_bootstrap_is_seeded_and_resamples_episodes():
    rng = np.random.default_rng(3)
    lengths = [20] * 30
    n = sum(lengths)
    df = frame_from_arrays(lengths, rng.random(n) < 0.3, rng.random(n) < 0.5, rng.random(n) < 0.2)
    sums = episode_sums(df, gamma=0.9, weighting="discounted")
    a = bootstrap_ratios([sums], n_resamples=300, seed=7)[0]
    b = bootstrap_ratios([sums], n_resamples=300, seed=7)[0]
    c = bootstrap_ratios([sums], n_resamples=300, seed=8)[0]
    np.testing.assert_array_equal(a["S"], b["S"])
    assert not np.array_equal(a["S"], c["S"])
    # the bootstrap spread of the mean matches the standard error of the per-episode sums
    per_ep = sums.table[:, 1]
    se = per_ep.std(ddof=1) / np.sqrt(len(per_ep))
    assert np.std(a["S"]) == pytest.approx(se, rel=0.25)
    # every episode has the same W, so W does not vary
    assert np.ptp(a["W"]) < 1e-12


def test_bootstrap_draws_every_episode_the_last_one_included_uniformly():
    """Each resample draws n episodes with replacement, each equally likely: on average once per resample,
    and the last episode is in about 1 - (1 - 1/n)^n of them (4000 resamples of 5)."""
    counts = np.concatenate(list(resample_counts(5, 4000, seed=1)))
    assert counts.shape == (4000, 5) and (counts.sum(axis=1) == 5).all()
    np.testing.assert_allclose(counts.mean(axis=0), 1.0, atol=0.06)
    assert (counts[:, -1] > 0).mean() == pytest.approx(1 - 0.8**5, abs=0.03)
