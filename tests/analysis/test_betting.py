"""The betting tests and confidence sequences: an independent reference, error rates against Monte Carlo
truth (fixed seeds), the bounds' monotonicity and intersection, chunking, the edges."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats
from scipy.optimize import minimize_scalar

from analysis import betting
from analysis.betting import BettingSequence, sequence
from analysis.estimators import episode_sums
from analysis.verdicts import episode_values, horizon_weight, ranges
from tests.analysis.analysis_logs import simulate_human


def reference_wealth(x, lo, hi, theta, alpha, side="above"):
    """log K_n at theta for every n, straight from the module docstring (plain loops, scipy for Kelly)."""
    y = [(v - lo) / (hi - lo) for v in x]
    m = (theta - lo) / (hi - lo)
    c, kelly_w, all_in_w, plug_w, out = 0.99, 0.4, 0.4, 0.2, []
    u, mu_m = ([1 - v for v in y], 1 - m) if side == "below" else (y, m)  # the bettor's view
    ss, var_prev = 0.0, 0.25
    for i in range(1, len(y) + 1):
        past = [v / mu_m - 1 for v in u[: i - 1]]
        f = 0.5 if i == 1 else 0.0 if sum(past) <= 0 else minimize_scalar(
            lambda t, past=past: -sum(math.log1p(t * c * p) for p in past), bounds=(0, 1), method="bounded",
            options={"xatol": 1e-12}).x
        lam = math.sqrt(2 * math.log(1 / alpha) / (var_prev * i * math.log(1 + i)))
        kelly_w *= 1 + f * c * (u[i - 1] / mu_m - 1)
        all_in_w *= 1 + c * (u[i - 1] / mu_m - 1)  # the largest safe bet at theta, from the first observation
        plug_w *= 1 + min(lam, c / mu_m) * (u[i - 1] - mu_m)
        out.append(math.log(kelly_w + all_in_w + plug_w))
        ss += (y[i - 1] - (0.5 + sum(y[:i])) / (i + 1)) ** 2  # the plug-in's running variance of y
        var_prev = (0.25 + ss) / (i + 1)
    return np.array(out)


@pytest.mark.parametrize("side", ["above", "below"])
def test_wealth_and_first_rejection_match_an_independent_reference(side):
    rng = np.random.default_rng(4)
    x = rng.uniform(0.0, 3.0, 40) if side == "above" else rng.uniform(-2.0, 1.0, 40)
    got = BettingSequence(lo=-2.0, hi=4.0, theta0=0.5, alpha=0.05)
    got.extend(x)
    ref = reference_wealth(x, -2.0, 4.0, 0.5, 0.05, side)
    logs = betting.log_factors(got.y, got.m0, side, got.f[side], betting.plug_in_bets(got.y, 0.05), got.m0)
    np.testing.assert_allclose(betting.mix(*(np.cumsum(x) for x in logs)), ref, rtol=1e-6, atol=1e-6)
    first = int(np.flatnonzero(ref >= math.log(1 / 0.05))[0]) + 1
    assert getattr(got, f"{side}_at") == first


def test_one_sided_level_is_alpha_not_alpha_over_2():
    """A sequence whose wealth at theta0 ends between 1/alpha and 2/alpha: rejected at alpha, not at alpha/2."""
    x = np.array([1.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0])
    seq = BettingSequence(lo=0.0, hi=1.0, theta0=0.5, alpha=0.05, binary=True)
    seq.extend(x)
    log_k = betting.mix(*(np.cumsum(a) for a in betting.log_factors(
        seq.y, 0.5, "above", seq.f["above"], betting.plug_in_bets(seq.y, 0.05), 0.5)))
    assert math.log(20) <= log_k.max() < math.log(40)
    assert seq.above_at is not None
    assert BettingSequence(lo=0.0, hi=1.0, theta0=0.5, alpha=0.025, binary=True).extend(x)["above"] is None


def _null_sample(kind, rng, n, theta):
    if kind == "two-point":  # the extreme null: all mass at the ends of [0, 1], mean theta
        return (rng.random(n) < theta).astype(float) * 1.0
    if kind == "beta":
        return rng.beta(theta * 2, (1 - theta) * 2, n)
    return np.where(rng.random(n) < 0.5, theta - 0.1, theta + 0.1)


@pytest.mark.parametrize("kind, theta", [("two-point", 0.2), ("beta", 0.3), ("symmetric", 0.6)])
def test_each_side_errs_at_most_alpha_at_every_n_under_optional_stopping(kind, theta):
    """Monte Carlo at the boundary (mean = theta exactly): the chance that a side EVER rejects within 40
    observations (looking after each) is at most alpha = 0.1. 400 sequences; the 99.9 % binomial bound."""
    rng = np.random.default_rng(11)
    ever = {"above": 0, "below": 0}
    for _ in range(400):
        seq = BettingSequence(lo=0.0, hi=1.0, theta0=theta, alpha=0.1, binary=kind == "two-point")
        at = seq.extend(_null_sample(kind, rng, 40, theta))
        for side in ever:
            ever[side] += at[side] is not None
    limit = stats.binom.ppf(0.999, 400, 0.1)
    assert ever["above"] <= limit and ever["below"] <= limit, ever


def test_bounds_cover_the_mean_at_their_level_and_a_shifted_mean_is_detected():
    """Coverage of each one-sided 0.9 bound (truth 0.3, 300 sequences of 30) and power for mean 0.55."""
    rng = np.random.default_rng(12)
    low_ok = high_ok = detected = 0
    for _ in range(300):
        s = sequence(rng.beta(0.6, 1.4, 30), lo=0.0, hi=1.0, theta0=0.3, alpha=0.1)
        low_ok += s.lower <= 0.3
        high_ok += s.upper >= 0.3
        detected += sequence(rng.beta(1.1, 0.9, 30), lo=0.0, hi=1.0, theta0=0.3, alpha=0.1).above_at is not None
    floor = stats.binom.ppf(0.001, 300, 0.9)
    assert low_ok >= floor and high_ok >= floor, (low_ok, high_ok)
    assert detected >= 0.9 * 300, detected


def test_verdict_and_bounds_agree_and_the_bounds_are_intersected_over_n():
    """Early evidence that later fades: the running bound keeps what an earlier n showed."""
    x = np.r_[np.ones(12), np.zeros(60)]
    s = sequence(x, lo=0.0, hi=1.0, theta0=0.3, alpha=0.05, binary=True)
    assert s.above_at is not None and s.lower >= 0.3
    early = sequence(x[:12], lo=0.0, hi=1.0, theta0=0.3, alpha=0.05, binary=True)
    assert s.lower == pytest.approx(early.lower, abs=1e-9)  # the later zeros do not undo it
    assert s.upper < early.upper and s.upper < s.lower  # they bring the upper one down: no constant mean fits
    inside = sequence(np.full(20, 0.5), lo=0.0, hi=1.0, theta0=0.5, alpha=0.05)
    assert inside.above_at is None and inside.below_at is None and inside.lower < 0.5 < inside.upper


def test_the_wealth_is_monotone_in_the_tested_mean():
    rng = np.random.default_rng(2)
    seq = BettingSequence(lo=-1.0, hi=2.0, theta0=0.0, alpha=0.05)
    seq.extend(rng.uniform(-1, 2, 50))
    lam = betting.plug_in_bets(seq.y, 0.05)
    grid = np.linspace(0.01, 0.99, 50)
    for side, sign in (("above", -1), ("below", 1)):
        w = [betting.mix(*(np.cumsum(a) for a in betting.log_factors(seq.y, m, side, seq.f[side], lam, seq.m0)))
             for m in grid]
        assert np.all(sign * np.diff(np.array(w), axis=0) >= -1e-12)


def test_chunks_do_not_change_anything():
    rng = np.random.default_rng(3)
    x = rng.uniform(0, 1, 150) ** 0.7
    whole = sequence(x, lo=0.0, hi=1.0, theta0=0.4, alpha=0.02)
    seq = BettingSequence(lo=0.0, hi=1.0, theta0=0.4, alpha=0.02)
    for i in range(0, 150, 7):
        seq.extend(x[i:i + 7])
    assert seq.state() == whole


def test_a_value_off_the_null_edge_refutes_it_with_certainty():
    """theta0 = lo: "mean <= lo" means every value is lo; the first value above it decides."""
    seq = BettingSequence(lo=0.0, hi=5.0, theta0=0.0, alpha=1e-6)
    assert seq.extend([0.0, 0.0, 0.0]) == {"above": None, "below": None}
    assert seq.extend([0.0, 1e-3, 0.0])["above"] == 5
    assert seq.state().lower >= 0.0


def test_values_outside_the_stated_range_are_refused():
    with pytest.raises(ValueError, match="outside its stated range"):
        sequence([0.5, 1.5], lo=0.0, hi=1.0, theta0=0.5, alpha=0.05)
    with pytest.raises(ValueError, match="hi > lo"):
        sequence([0.5], lo=1.0, hi=1.0, theta0=0.5, alpha=0.05)
    with pytest.raises(ValueError, match="other than 0 or 1"):
        sequence([0.5], lo=0.0, hi=1.0, theta0=0.5, alpha=0.05, binary=True)


def test_a_theta_outside_the_range_is_refuted_at_the_first_observation():
    assert sequence([2.0], lo=1.0, hi=3.0, theta0=0.0, alpha=1e-9).above_at == 1
    assert sequence([2.0, 2.5], lo=1.0, hi=3.0, theta0=4.0, alpha=1e-9).below_at == 1


def test_the_all_in_bettor_finds_a_consistent_violation_in_fewer_episodes():
    """Issue #35 (power at few episodes): errors in control at 0.3 checked as 0.05, 5 episodes of 20 steps:
    200 logs, the tight test's 'mean D > 0' concluded in 72 (the Kelly and plug-in bettors of the first
    version, without the all-in one: 55)."""
    lo, hi = ranges(0.0, 0.05, 0.95, horizon_weight(0.95, 20))["tight"]
    found = 0
    for seed in range(200):
        df = simulate_human(n_episodes=5, horizon=20, p_violate=0.2, kappa=0.0, epsilon=0.3, seed=300 + seed)
        d = episode_values(episode_sums(df, gamma=0.95, weighting="discounted"), 0.0, 0.05)["tight"]
        found += sequence(d, lo=lo, hi=hi, theta0=0.0, alpha=0.01).above_at is not None
    assert found >= 65, found
