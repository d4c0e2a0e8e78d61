"""What every artefact shares: tiers, budgets, workers (the statistics: tests/analysis/test_seeds.py)."""

import pytest

from paper_figures import _common as c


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
