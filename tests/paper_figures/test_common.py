"""The statistics and table helpers every artefact uses."""

import numpy as np
import pandas as pd
import pytest

from paper_figures import _common as c


def test_bootstrap_interval_brackets_the_mean_and_collapses_without_spread():
    m, lo, hi = c.bootstrap_ci([0.0, 0.2, 0.4, 0.6, 1.0])
    assert m == pytest.approx(0.44) and lo < m < hi and 0.0 <= lo and hi <= 1.0
    assert c.bootstrap_ci([0.5]) == (0.5, 0.5, 0.5)  # one seed: no spread to resample
    assert c.bootstrap_ci([1.0, 1.0, 1.0]) == (1.0, 1.0, 1.0)
    assert all(np.isnan(v) for v in c.bootstrap_ci([float("nan")]))


def test_iqm_ignores_the_outer_quartiles():
    assert c.iqm(np.array([0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 100.0])) == pytest.approx(1.0)


def test_compare_needs_disjoint_intervals_and_flags_single_seeds():
    assert c.compare([0.9, 1.0, 0.95], [0.0, 0.05, 0.1]) == "better"
    assert c.compare([0.0, 0.05, 0.1], [0.9, 1.0, 0.95]) == "worse"
    assert c.compare([5, 6, 7], [50, 60, 70], higher_is_better=False) == "better"  # fewer crashes
    assert c.compare([0.0, 1.0, 0.5], [0.2, 0.6, 0.4]) == "tied"
    assert c.compare([0.3], [0.1]) == "higher (1 seed)"


def test_fmt_ci_and_markdown_table():
    assert c.fmt_ci(0.5, 0.3, 0.7) == "0.50 [0.30, 0.70]"
    assert c.fmt_ci(0.181, 0.179, 0.182) == "0.18"  # the interval rounds to the point
    assert c.fmt_ci(float("nan"), float("nan"), float("nan")) == "–"
    md = c.markdown_table(pd.DataFrame({"a": [1, None], "b": ["x", "y"]}))
    assert md.splitlines() == ["| a | b |", "|---|---|", "| 1.0 | x |", "|  | y |"]


def test_tiers():
    assert (c.tier(), c.tier(quick=True), c.tier(full=True)) == ("standard", "quick", "full")
    with pytest.raises(ValueError):
        c.tier(quick=True, full=True)
    assert set(c.BUDGETS) == set(c.TIERS) and all(set(b) == set(c.BUDGETS["full"]) for b in c.BUDGETS.values())


def test_the_cheap_tasks_run_five_seeds_outside_the_quick_tier_and_the_others_three():
    for level in ("standard", "full"):
        seeds = {task: b[1] for task, b in c.BUDGETS[level].items()}
        assert all(len(seeds[t]) == 5 for t in c.MINIGRID), level
        assert len(seeds["highway"]) == 3 and len(seeds["metadrive"]) >= 1, level


def test_workers_must_be_a_positive_integer_and_name_the_bad_value(monkeypatch):
    monkeypatch.setattr(c, "WORKERS", 1)
    c.set_workers(2)
    assert c.WORKERS == 2
    for bad in (0, -1, 1.5, True, "2"):
        with pytest.raises(ValueError, match=repr(bad).replace("(", r"\(").replace(".", r"\.")):
            c.set_workers(bad)
    assert c.WORKERS == 2


def test_the_cli_rejects_zero_workers(capsys):
    from paper_figures.__main__ import main

    with pytest.raises(SystemExit):
        main(["--workers", "0", "bound"])
    assert "workers must be a positive integer, got 0" in capsys.readouterr().err
