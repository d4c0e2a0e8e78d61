"""``python -m paper_figures metadrive_table1`` (issue 30): its two verdicts, yes and no, and its files."""

import pandas as pd

from paper_figures.metadrive_runs import group_table, planned, read_study
from paper_figures.metadrive_table1 import goal_verdicts, make, order_verdicts

FILES = ["metadrive_table1.md", "metadrive_table1.csv", "metadrive_table1.png", "metadrive_table1.pdf"]
HIGH, LOW = [(1.0, 0.95, 0.20), (1.0, 1.0, 0.22), (1.0, 0.95, 0.21)], [(0.30, 0.30, 0.20), (0.35, 0.30, 0.22),
                                                                       (0.30, 0.25, 0.21)]
#: baselines the paper's way round: below PVP's HIGH in success, above it in human data
BELOW = [("authors", "haco", [(0.10, 0.10, 0.50), (0.15, 0.15, 0.55)]),
         ("authors", "iwr", [(0.30, 0.30, 0.80), (0.35, 0.35, 0.82)]),
         ("authors", "hg-dagger", [(0.05, 0.05, 0.75), (0.10, 0.10, 0.77)]),
         ("none", "td3", [(0.00, 0.00, 0.0), (0.05, 0.05, 0.0)])]


def _table(dirs):
    return group_table(read_study(dirs)[0])


def test_the_goal_is_reached_by_a_pvp_row_with_its_three_conditions_and_clear_intervals(tmp_path, md_study):
    goal, overall = goal_verdicts(_table(md_study(tmp_path, [("authors", "pvp", LOW), ("idm-guard", "pvp", HIGH)])))
    assert overall == "yes"
    rows = goal.set_index(["protocol", "method"])
    assert rows.loc[("idm-guard", "PVP"), ["goal", "by the intervals"]].tolist() == ["yes", "clear"]
    assert rows.loc[("authors", "PVP"), ["goal", "by the intervals"]].tolist() == ["no", "clear"]
    assert rows.loc[("authors", "PVP-released"), "goal"] == "not run"


def test_the_goal_is_not_reached_when_one_condition_fails(tmp_path, md_study):
    much_human = [(t, v, 0.6) for t, v, _ in HIGH]  # success as the goal asks, but 0.6 human data
    weak_val = [(t, 0.6, r) for t, _, r in HIGH]  # best-on-test as the goal asks, val-selected 0.6
    goal, overall = goal_verdicts(_table(md_study(tmp_path, [("authors", "pvp", much_human),
                                                             ("idm-guard", "pvp-released", weak_val)])))
    assert overall == "no"
    assert goal.set_index(["protocol", "method"]).loc[("idm-guard", "PVP-released"), "goal"] == "no"
    edge = goal_verdicts(_table(md_study(tmp_path / "edge", [("authors", "pvp", [(0.9, 0.8, 0.2)])])))[0]
    assert edge.iloc[0][["goal", "by the intervals"]].tolist() == ["yes", "within the intervals"]  # one seed
    one = goal_verdicts(_table(md_study(tmp_path / "one", [("authors", "pvp", [(0.95, 0.95, 0.6)])])))[0]
    assert one.iloc[0][["goal", "by the intervals"]].tolist() == ["no", "within the intervals"]  # no seed spread
    assert goal_verdicts(group_table(read_study([])[0], planned()))[1] == "not run"


def test_the_papers_ordering_reproduces_with_disjoint_intervals(tmp_path, md_study):
    order, overall = order_verdicts(_table(md_study(tmp_path, [("authors", "pvp", HIGH), *BELOW])))
    assert overall == "reproduces"
    line = order.set_index(["method", "statistic"]).loc[("PVP", "best-on-test")]
    assert line["vs HACO"] == "success above, human data below" and line["vs TD3"] == "success above"
    assert order.set_index(["method", "statistic"]).loc[("PVP-released", "best-on-test"), "verdict"] == "not run"


def test_the_papers_ordering_does_not_hold_when_a_baseline_is_above_pvp(tmp_path, md_study):
    strong = [("authors", "hg-dagger", [(1.0, 1.0, 0.75), (1.0, 1.0, 0.77)])]
    cases = [("authors", "pvp", LOW), *[c for c in BELOW if c[1] != "hg-dagger"], *strong]
    order, overall = order_verdicts(_table(md_study(tmp_path, cases)))
    assert overall == "does not"
    assert order.iloc[0]["vs HG-DAgger"] == "success below, human data below"


def test_the_papers_ordering_is_undecided_on_overlap_and_not_run_with_a_row_missing(tmp_path, md_study):
    close = [("authors", "haco", [(0.90, 0.90, 0.50), (1.0, 1.0, 0.55)])]
    cases = [("authors", "pvp", HIGH), *[c for c in BELOW if c[1] != "haco"], *close]
    order, overall = order_verdicts(_table(md_study(tmp_path / "a", cases)))
    assert (overall, order.iloc[0]["vs HACO"]) == ("undecided", "success overlap, human data below")
    order, overall = order_verdicts(_table(md_study(tmp_path / "b", [("authors", "pvp", HIGH), *BELOW[:2]])))
    assert overall == "not run (HG-DAgger, TD3)"


def test_the_quick_tier_trains_three_tiny_runs_and_reports_them(metadrive_quick):
    out, dirs = metadrive_quick
    assert len(dirs) == 3 and all((out / f).stat().st_size > 0 for f in FILES)
    table = pd.read_csv(out / "metadrive_table1.csv").set_index(["protocol", "algo"])
    assert table.loc[("authors", "pvp"), ["n", "planned", "status"]].tolist() == [1, 1, "runs"]
    md = (out / "metadrive_table1.md").read_text()
    assert "best-on-test (optimistic)" in md and "two-stage bootstrap" in md and "0.857" in md
    assert "## The paper's ordering under the authors' human: **not run (HACO, IWR, TD3)**" in md


def test_reading_a_runs_directory_trains_nothing_and_lays_out_the_plan(tmp_path, md_study):
    md_study(tmp_path / "study" / "runs", [("authors", "pvp", HIGH)])
    files = make(tmp_path / "out", runs_dir=tmp_path / "study")
    assert sorted(p.name for p in files) == sorted(FILES)
    table = pd.read_csv(tmp_path / "out" / "metadrive_table1.csv")
    assert table.planned.sum() == len(planned()) and table.n.sum() == 3  # the plan's rows; the three runs only
    assert (table.status == "not run").sum() == len(table) - 1
    assert sorted(p.name for p in (tmp_path / "study").iterdir()) == ["runs"]  # no sweep index, no new run
    assert len(list((tmp_path / "study" / "runs").iterdir())) == 3


def test_the_committed_reading_writes_every_file(tmp_path):
    files = make(tmp_path)  # the committed runs, whatever the lead has committed so far
    assert sorted(p.name for p in files) == sorted(FILES) and all(p.stat().st_size > 0 for p in files)


def test_the_notes_count_the_runs_of_each_learner_precision(tmp_path, md_study):
    from paper_figures.metadrive_table1 import precision_note

    runs = read_study(md_study(tmp_path / "runs", [("authors", "pvp", HIGH)]))[0]
    resolved = runs.precision.iloc[0]
    assert resolved in ("bf16", "fp32") and (runs.precision == resolved).all()  # "auto" resolved in config.toml
    runs.loc[0, "precision"] = "fp32" if resolved == "bf16" else "bf16"
    note = precision_note(runs)
    assert "bf16 in 2 runs, fp32 in 1 runs" in note or "bf16 in 1 runs, fp32 in 2 runs" in note
    assert precision_note(runs.iloc[:0]).endswith("no runs")
