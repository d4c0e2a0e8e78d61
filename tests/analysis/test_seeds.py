"""Statistics over seeds (analysis.seeds): the one implementation that report and paper_figures use."""

import numpy as np
import pytest

from analysis import seeds


def test_bootstrap_interval_brackets_the_mean_and_collapses_without_spread():
    m, lo, hi = seeds.bootstrap_ci([0.0, 0.2, 0.4, 0.6, 1.0])
    assert m == pytest.approx(0.44) and lo < m < hi and 0.0 <= lo and hi <= 1.0
    assert seeds.bootstrap_ci([0.5]) == (0.5, 0.5, 0.5)  # one seed: no spread to resample
    assert seeds.bootstrap_ci([1.0, 1.0, 1.0]) == (1.0, 1.0, 1.0)
    assert all(np.isnan(v) for v in seeds.bootstrap_ci([float("nan")]))
    assert seeds.bootstrap_ci([0.1, None, float("inf"), 0.3])[0] == pytest.approx(0.2)  # non-finite dropped


def test_the_interval_is_seeded_and_takes_any_statistic():
    x = [0.0, 0.1, 0.5, 0.6, 0.9, 1.0]
    assert seeds.bootstrap_ci(x) == seeds.bootstrap_ci(list(x))  # the same values, the same interval
    point, low, high = seeds.bootstrap_ci(x, statistic=seeds.iqm)
    assert point == pytest.approx(seeds.iqm(np.asarray(x))) and low <= point <= high


def test_iqm_ignores_the_outer_quartiles():
    assert seeds.iqm(np.array([0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 100.0])) == pytest.approx(1.0)


def test_summary_has_the_mean_its_std_and_its_interval():
    s = seeds.summary([0.2, 0.4, float("nan")])
    assert s["n"] == 2 and s["mean"] == pytest.approx(0.3) and s["std"] == pytest.approx(np.std([0.2, 0.4], ddof=1))
    assert (s["low"], s["high"]) == seeds.bootstrap_ci([0.2, 0.4])[1:]
    one = seeds.summary([0.7])
    assert one["mean"] == one["low"] == one["high"] == 0.7 and np.isnan(one["std"])


def test_compare_needs_disjoint_intervals_and_flags_single_seeds():
    assert seeds.compare([0.9, 1.0, 0.95], [0.0, 0.05, 0.1]) == "better"
    assert seeds.compare([0.0, 0.05, 0.1], [0.9, 1.0, 0.95]) == "worse"
    assert seeds.compare([5, 6, 7], [50, 60, 70], higher_is_better=False) == "better"  # fewer crashes
    assert seeds.compare([0.0, 1.0, 0.5], [0.2, 0.6, 0.4]) == "tied"
    assert seeds.compare([0.3], [0.1]) == "higher (1 seed)"
    assert seeds.compare([], [0.1]) == "n/a"


def test_fmt_ci_rounds_and_takes_a_format_spec():
    assert seeds.fmt_ci(0.5, 0.3, 0.7) == "0.50 [0.30, 0.70]"
    assert seeds.fmt_ci(0.181, 0.179, 0.182) == "0.18"  # the interval rounds to the point
    assert seeds.fmt_ci(float("nan"), float("nan"), float("nan")) == "–"
    assert seeds.fmt_ci(1234.5, 1000.0, 1500.0, spec=".3g") == "1.23e+03 [1e+03, 1.5e+03]"


def test_paper_figures_and_the_sweep_report_use_these_functions_not_their_own():
    from paper_figures import _common as c
    from pvp_hitl.sweeps import report

    assert (c.bootstrap_ci, c.iqm, c.compare, c.fmt_ci, c.finite) == (
        seeds.bootstrap_ci, seeds.iqm, seeds.compare, seeds.fmt_ci, seeds.finite)
    assert report.summary is seeds.summary and report.fmt_ci is seeds.fmt_ci


def test_the_success_interval_counts_the_scenes_and_the_seeds():
    success_ci = seeds.success_ci
    assert success_ci([0.0], [20])[:2] == (0.0, 0.0)  # the interval holds the observed mean
    assert success_ci([0.0], [20])[2] > 0.05  # 0 of 20 scenes does not exclude a success rate of 5 %
    assert success_ci([1.0, 1.0, 1.0], [20, 20, 20])[1] < 0.99
    width = lambda ci: ci[2] - ci[1]  # noqa: E731
    assert width(success_ci([0.5], [200])) < width(success_ci([0.5], [20]))  # more scenes, narrower
    assert width(success_ci([0.2, 0.8], [20, 20])) > width(success_ci([0.5, 0.5], [20, 20]))  # seeds that differ
    assert success_ci([0.3, 0.6], [20, 20]) == success_ci([0.3, 0.6], [20, 20])  # a fixed generator
    assert all(v != v for v in success_ci([], []))  # NaN without a rate
