"""The bound's verdicts (analysis/verdicts.py): G_H, the first side a sequence concludes, the per-episode values and
their ranges, and the anytime-valid mean test (docs/design.md, "The bound"; the paper's appendix D)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from analysis.estimators import QUANTITIES, EpisodeSums
from analysis.intervals import Estimate
from analysis.verdicts import (
    HOLDS,
    INCONCLUSIVE,
    VIOLATED,
    Verdict,
    decide,
    episode_values,
    horizon_weight,
    mean_test,
    ranges,
)


def test_horizon_weight_is_the_discounted_steps_of_the_longest_episode():
    assert horizon_weight(0.9, 20) == pytest.approx(sum(0.9**t for t in range(20)))
    assert horizon_weight(0.9, 1) == pytest.approx(1.0)
    assert horizon_weight(0.9, None) == pytest.approx(10.0)


@pytest.mark.parametrize(("above_at", "below_at", "side", "verdict"), [
    (3, None, "above", VIOLATED), (3, 5, "above", VIOLATED), (5, 3, "above", HOLDS), (4, 4, "above", VIOLATED),
    (None, 2, "above", HOLDS), (None, None, "above", INCONCLUSIVE), (3, None, "below", HOLDS),
    (None, 2, "below", VIOLATED),
])
def test_decide_takes_the_side_concluded_first_and_a_tie_is_a_violation(above_at, below_at, side, verdict):
    assert decide(SimpleNamespace(above_at=above_at, below_at=below_at), violated_side=side) == verdict


def test_mean_test_of_mean_at_most_0_holds_on_negatives_is_violated_on_positives_and_margin_is_minus_the_mean():
    low = mean_test(np.full(40, -0.5), -1.0, 1.0, 0.9, "h")
    assert low.verdict == HOLDS and low.margin.value == pytest.approx(0.5) and low.margin.low > 0
    assert low.decided_at is not None and low.extra["range"] == [-1.0, 1.0] and low.extra["hypothesis"] == "h"
    high = mean_test(np.full(40, 0.5), -1.0, 1.0, 0.9, "h")
    assert high.verdict == VIOLATED and high.margin.high < 0
    few = mean_test(np.array([0.1, -0.1]), -1.0, 1.0, 0.9, "h")
    assert few.verdict == INCONCLUSIVE and few.decided_at is None
    empty = mean_test(np.array([]), -1.0, 1.0, 0.9, "h")
    assert empty.verdict == INCONCLUSIVE and np.isnan(empty.margin.value)


def _sums(rows: list[dict[str, float]], gamma: float) -> EpisodeSums:
    table = np.array([[row.get(q, 0.0) for q in QUANTITIES] for row in rows])
    return SimpleNamespace(table=table, gamma=gamma)  # the two fields episode_values reads


def test_episode_values_split_the_tight_value_into_misses_and_errors():
    kappa, epsilon, gamma = 0.1, 0.2, 0.9
    # C = (1 - I) Cn + I Ch, so wC = wMiss + wICh
    row = {"w": 5.0, "wI": 2.0, "wC": 1.5, "wMiss": 1.0, "wICh": 0.5}
    v = {k: float(x[0]) for k, x in episode_values(_sums([row], gamma), kappa, epsilon).items()}
    assert v["tight"] == pytest.approx(1.5 - 0.1 * 5 - 0.2 * 2)
    assert v["miss"] == pytest.approx(1.0 - 0.1 * 5) and v["error"] == pytest.approx(0.5 - 0.2 * 2)
    assert v["tight"] == pytest.approx(v["miss"] + v["error"])
    assert v["stated_low"] == pytest.approx(0.1 * 10 + 0.2 * 2 - 1.5)
    assert v["stated_high"] == pytest.approx(0.3 * 10 - 1.5)


def test_each_episode_value_lies_in_its_range_at_the_extremes_of_an_episode():
    kappa, epsilon, gamma, horizon = 0.1, 0.2, 0.9, 12
    weight = horizon_weight(gamma, horizon)
    w = weight  # the longest episode, every step weighted
    extremes = [{"w": w}, {"w": w, "wC": w, "wMiss": w}, {"w": w, "wI": w, "wC": w, "wICh": w}, {"w": w, "wI": w}]
    values = episode_values(_sums(extremes, gamma), kappa, epsilon)
    rng = ranges(kappa, epsilon, gamma, weight)
    for name, x in values.items():
        lo, hi = rng[name]
        assert np.all(x >= lo - 1e-12) and np.all(x <= hi + 1e-12), name
        assert min(x) == pytest.approx(lo) or max(x) == pytest.approx(hi), name  # the range is reached


def test_a_verdict_serialises_its_nested_estimates_and_verdicts():
    inner = Verdict(HOLDS, Estimate(0.1, 0.0, 0.2), 0.9)
    out = Verdict(VIOLATED, Estimate(-0.1, float("nan"), 0.0), 0.9, {"miss": inner, "decided_at": 3}).to_dict()
    assert out["margin"] == {"value": -0.1, "low": None, "high": 0.0} and out["decided_at"] == 3
    assert out["miss"] == {"verdict": HOLDS, "margin": {"value": 0.1, "low": 0.0, "high": 0.2}, "confidence": 0.9}
