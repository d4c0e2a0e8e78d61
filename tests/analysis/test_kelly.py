"""analysis/kelly.py: the Kelly fractions of the betting test (each the maximiser of the past log-wealth), the
payoffs they bet on, and the steps at which they are refitted."""

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from analysis import kelly as kelly_mod
from analysis.kelly import excess, kelly, kelly_binary, mirror, refit_points


def test_kelly_fractions_maximise_the_past_log_wealth():
    rng = np.random.default_rng(5)
    a = rng.uniform(-1, 3, 30)
    got = kelly(a, np.arange(1, 30))
    for i, f in zip(range(1, 30), got, strict=True):
        ref = minimize_scalar(lambda t, i=i: -np.log1p(t * 0.99 * a[:i]).sum(), bounds=(0, 1), method="bounded",
                              options={"xatol": 1e-12}).x
        assert f == pytest.approx(ref if a[:i].sum() > 0 else 0.0, abs=1e-6)
    y = (rng.random(40) < 0.6).astype(float)
    closed = kelly_binary(y, 0.3, "above")
    np.testing.assert_allclose(closed[1:], kelly(excess(y, 0.3, "above"), np.arange(1, 40)), atol=1e-6)
    assert closed[0] == 0.5


def test_the_payoff_is_y_over_m_minus_1_above_and_its_mirror_image_below():
    y = np.array([0.0, 0.25, 1.0])
    assert excess(y, 0.5, "above").tolist() == [-1.0, -0.5, 1.0]
    assert excess(y, 0.5, "below").tolist() == [1.0, 0.5, -1.0]
    assert mirror(y, 0.2, "below")[0].tolist() == [1.0, 0.75, 0.0]
    with pytest.raises(ValueError, match="side must be 'above' or 'below', got 'left'"):
        mirror(y, 0.5, "left")


def test_the_fraction_is_refitted_at_every_step_below_64_then_once_per_factor_1_05_band():
    points = refit_points(0, 2000)
    assert points[:63].tolist() == list(range(1, 64))
    later = points[points >= 64]
    bands = np.floor(np.log(later) / np.log(1.05))
    assert len(set(bands)) == len(later) and np.all(np.diff(bands) >= 1)  # one refit per band, each band once
    assert refit_points(100, 101).size <= 1 and refit_points(5, 8).tolist() == [5, 6, 7]


def test_rows_of_payoffs_give_each_rows_own_fractions_and_chunking_changes_nothing(monkeypatch):
    rng = np.random.default_rng(7)
    a = rng.uniform(-1, 2, (3, 50))
    points = np.arange(1, 50)
    rows = kelly(a, points)
    assert rows.shape == (3, 49)
    for r in range(3):
        np.testing.assert_allclose(rows[r], kelly(a[r], points), atol=1e-12)
    monkeypatch.setattr(kelly_mod, "CELLS", 200)  # a few points per chunk
    np.testing.assert_allclose(kelly(a[0], points), rows[0], atol=1e-12)
