"""analysis.intervals: the binomial and percentile intervals, at closed forms and against scipy."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from analysis import estimators
from analysis.intervals import (
    Estimate,
    check_confidence,
    clopper_pearson,
    kish_ess,
    percentile_interval,
    weighted_rate_interval,
    wilson,
)


def test_binomial_intervals_at_their_closed_forms_and_the_weighted_rate_picks_between_them():
    lo, hi = clopper_pearson(0, 10, 0.95)
    assert lo == 0.0 and hi == pytest.approx(1 - 0.025 ** (1 / 10))
    lo, hi = clopper_pearson(10, 10, 0.95)
    assert hi == 1.0 and lo == pytest.approx(0.025 ** (1 / 10))
    lo, hi = wilson(0.5, 100, 0.95)
    assert (lo, hi) == pytest.approx((0.4038, 0.5962), abs=1e-4)
    assert kish_ess(np.ones(50)) == pytest.approx(50)
    assert kish_ess(0.5 ** np.arange(100)) == pytest.approx(3.0, rel=1e-6)
    # uniform weights -> Clopper-Pearson on counts; discounted -> Wilson at the Kish ESS
    x = np.r_[np.ones(3), np.zeros(17)]
    e = weighted_rate_interval(x, np.ones(20), 0.9)
    assert (e.low, e.high) == pytest.approx(clopper_pearson(3, 20, 0.9))
    w = 0.9 ** np.arange(20)
    e = weighted_rate_interval(x, w, 0.9)
    p = float(np.sum(w * x) / w.sum())
    assert e.value == pytest.approx(p)
    assert (e.low, e.high) == pytest.approx(wilson(p, kish_ess(w), 0.9))


def test_percentile_interval_is_two_sided_at_the_confidence_and_contains_the_point_value():
    samples = np.linspace(0.0, 1.0, 1001)
    e = percentile_interval(samples, 0.5, 0.9)
    assert (e.low, e.high) == pytest.approx((0.05, 0.95))  # alpha/2 in each tail, not alpha
    assert percentile_interval(samples, 2.0, 0.9).high == 2.0  # widened to the point value
    assert percentile_interval(samples, -1.0, 0.9).low == -1.0


def test_our_clopper_pearson_is_scipys_exact_interval_on_integer_counts():
    """Kept because callers pass fractional effective counts, which scipy's binomtest refuses."""
    for k, n in ((0, 10), (3, 10), (10, 10), (17, 250)):
        ci = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="exact")
        assert clopper_pearson(k, n, 0.95) == pytest.approx((ci.low, ci.high), abs=1e-12)
    low, high = clopper_pearson(2.5, 7.3, 0.95)  # fractional: defined, inside [0, 1]
    assert 0 < low < 2.5 / 7.3 < high < 1


def test_weighted_rate_interval_of_no_weight_is_undefined_and_of_a_constant_indicator_degenerate():
    e = weighted_rate_interval(np.ones(3), np.zeros(3), 0.9)
    assert np.isnan([e.value, e.low, e.high]).all()
    e = weighted_rate_interval(np.zeros(40), np.ones(40), 0.9)
    assert e.value == 0.0 and e.low == 0.0 and 0 < e.high < 0.1


@pytest.mark.parametrize("bad", [0.0, 1.0, -0.5, 1.5])
def test_a_confidence_outside_the_open_unit_interval_is_refused_naming_it(bad):
    with pytest.raises(ValueError, match=f"confidence must be in \\(0, 1\\), got {bad!r}"):
        check_confidence(bad)
    with pytest.raises(ValueError, match="confidence"):
        wilson(0.5, 10, bad)


def test_estimate_to_dict_writes_undefined_ends_as_none():
    assert Estimate(0.5, float("nan"), 1.0).to_dict() == {"value": 0.5, "low": None, "high": 1.0}


def test_the_estimators_module_still_exports_the_intervals():
    """Moved here from analysis.estimators (issue 32); code importing them from there keeps working."""
    assert estimators.clopper_pearson is clopper_pearson and estimators.Estimate is Estimate
    assert set(estimators.__all__) >= {"Estimate", "clopper_pearson", "wilson", "kish_ess", "weighted_rate_interval",
                                       "percentile_interval", "check_confidence"}
