"""What every artefact shares: tiers, budgets, workers (the statistics: tests/analysis/test_seeds.py)."""

from pathlib import Path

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


def test_workers_are_honoured_in_the_quick_tier_too(monkeypatch):
    monkeypatch.setattr(c, "WORKERS", None)
    assert (c.workers("quick"), c.workers("standard")) == (c.QUICK_WORKERS, 1)  # without --workers
    c.set_workers(1)
    assert (c.workers("quick"), c.workers("standard")) == (1, 1)


def test_the_default_runs_directory_is_under_the_working_directory_not_the_package(tmp_path, monkeypatch):
    import paper_figures

    monkeypatch.chdir(tmp_path)
    where = c.RUNS_DIR.resolve()
    assert where.is_relative_to(tmp_path) and not where.is_relative_to(Path(paper_figures.__file__).parent)


def test_bars_of_zero_are_drawn_and_an_all_zero_count_axis_runs_from_0_to_1():
    fig = c.new_figure()
    ax = fig.subplots()
    c.bar_panel(ax, [(0, [0.0, 0.0], "tab:red", None), (1, [], "tab:gray", None)], rate=False)
    assert ax.get_ylim() == (0.0, 1.0)
    assert [t.get_text() for t in ax.texts] == ["0", "no run"]  # the zero bar's mean, the group without runs
    rates = c.new_figure().subplots()
    c.bar_panel(rates, [(0, [0.5, 1.0], "tab:red", "pvp")], rate=True)
    assert rates.get_ylim() == (0.0, 1.12) and rates.get_legend_handles_labels()[1] == ["pvp"]


def test_the_band_legend_says_what_the_shaded_band_is():
    ax = c.new_figure().subplots()
    ax.plot([0, 1], [0, 1], label="pvp")
    c.band_legend(ax)
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["pvp", f"shaded: {c.BAND}"]


def test_the_cli_rejects_zero_workers(capsys):
    from paper_figures.__main__ import main

    with pytest.raises(SystemExit):
        main(["--workers", "0", "bound"])
    assert "workers must be a positive integer, got 0" in capsys.readouterr().err


def test_shown_path_is_relative_to_the_repository_inside_it_and_unchanged_outside(tmp_path):
    inside = c.RESULTS_DIR / "metadrive_table1" / "runs"
    assert c.shown_path(inside) == "paper_figures/results/metadrive_table1/runs"
    assert c.shown_path(str(tmp_path)) == str(tmp_path)
