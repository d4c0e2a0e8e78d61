"""``python -m paper_figures human_sweep``: cells, verdicts, the bound and the files (issue #31)."""

import json
import re

import pandas as pd
import pytest

from paper_figures.human_settings import planned_dirs, read_runs, run_dirs, study_design
from paper_figures.human_sweep import cells, make, report, verdicts

FILES = ["human_sweep.png", "human_sweep.pdf", "human_sweep_axes.png", "human_sweep_axes.pdf", "human_sweep_axes.csv",
         "human_sweep_share.png", "human_sweep_share.pdf", "human_sweep_share.csv",
         "human_sweep_tuned.csv", "human_sweep_tuned_verdicts.csv",
         "human_sweep.csv", "human_sweep.md", "human_sweep_verdicts.csv",
         "human_sweep_verdicts.md", "human_sweep_bound.csv", "human_sweep_runs.csv"]


def _grid(tmp_path, study_run, cases):
    for i, (human, algo, values) in enumerate(cases):
        for seed, v in enumerate(values):
            study_run(tmp_path / "runs" / f"{algo}-{i}-s{seed}", algo=algo, seed=seed, human=json.loads(human),
                      success=v)
    runs, _ = read_runs(run_dirs(tmp_path / "runs"))
    runs["cpu_hours"] = 0.0
    return runs


def test_pvp_is_compared_with_the_best_baseline_of_each_human_setting(tmp_path, study_run):
    runs = _grid(tmp_path, study_run, [
        ('{"epsilon": 0.3}', "pvp", [0.9, 0.92, 0.95]), ('{"epsilon": 0.3}', "hg-dagger", [0.5, 0.55, 0.6]),
        ('{"epsilon": 0.3}', "iwr", [0.2, 0.25, 0.3]),
        ('{"kappa": 0.5}', "pvp", [0.1, 0.15, 0.2]), ('{"kappa": 0.5}', "iwr", [0.8, 0.85, 0.9]),
        ('{"kappa": 0.5}', "hg-dagger", [0.5, 0.1, 0.3]),
        ("{}", "pvp", [0.9]), ("{}", "hg-dagger", [0.8, 0.9, 1.0]),
        ('{"delay": 3}', "pvp", [0.5, 0.6]),
        ('{"lapse_length": 20, "kappa": 0.3}', "pvp", [0.5, 0.6]),
        ('{"lapse_length": 20, "kappa": 0.3}', "hg-dagger", [0.9, 0.95]), ('{"lapse_length": 20, "kappa": 0.3}',
                                                                         "iwr", [1.0]),
        ("{}", "dqn", [1.0, 1.0, 1.0]),  # no human: never the best baseline
        ('{"epsilon": 0.3}', "bc", [0.96, 0.97, 0.98]),  # all its data the human's: best, but not interactive
    ])
    table = verdicts(cells(runs, study_design([])[0]), runs).set_index("human")
    assert table.loc["ε 0.3", ["best baseline", "PVP vs best baseline"]].tolist() == ["BC", "worse"]
    assert table.loc["ε 0.3", ["best interactive baseline", "PVP vs best interactive baseline"]].tolist() == [
        "HG-DAgger", "better"]
    assert table.loc["κ 0.5", ["best interactive baseline", "PVP vs best interactive baseline"]].tolist() == [
        "IWR", "worse"]  # no BC: the same as the best baseline
    assert table.loc["κ 0.5", ["best baseline", "PVP vs best baseline"]].tolist() == ["IWR", "worse"]
    assert table.loc["perfect", ["best baseline", "PVP vs best baseline"]].tolist() == ["HG-DAgger", "n/a"]
    assert table.loc["perfect", "why n/a"] == "fewer than 2 seeds (PVP 1, hg-dagger 3)"
    assert table.loc["delay 3", ["PVP vs best baseline", "why n/a"]].tolist() == ["n/a", "no baseline runs"]
    lapses = table.loc["lapses L 20 at κ 0.3"]  # IWR's one seed is higher, but a verdict needs two
    assert lapses[["best baseline", "PVP vs best baseline"]].tolist() == ["HG-DAgger", "worse"]
    assert lapses["baselines with one seed (not compared)"] == "IWR 1.00 (n=1)"
    assert table.loc["ε 0.3", "baselines with one seed (not compared)"] == "–"
    assert "no human" not in table.index


def test_cells_the_specs_plan_without_runs_are_no_runs_and_the_others_not_in_study(tmp_path, study_run):
    spec = {"base": {"task": "minigrid-fourroom", "steps": 2000},
            "axes": {"algo": ["pvp", "hg-dagger"], "seed": [0, 1], "human.epsilon": [0.3, 0.0]}}
    runs = _grid(tmp_path, study_run, [('{"epsilon": 0.3}', "pvp", [0.4, 0.5]), ('{"kappa": 0.5}', "iwr", [0.6])])
    table = cells(runs, study_design([spec])[0]).set_index(["algo", "human"])
    assert table.loc[("pvp", "ε 0.3"), ["status", "runs", "planned", "seeds"]].tolist() == ["runs", 2, 2, "0 1"]
    assert table.loc[("pvp", "ε 0.3"), "success_mean"] == pytest.approx(0.45)
    assert table.loc[("hg-dagger", "ε 0.3"), "status"] == "no runs"
    assert table.loc[("iwr", "perfect"), "status"] == "not in study"
    assert table.loc[("pvp", "κ 0.5"), "status"] == "not in study"
    out = tmp_path / "out"
    report(run_dirs(tmp_path / "runs"), [spec], out, "hand-made")
    md = (out / "human_sweep.md").read_text()
    assert re.search(r"\| HG-DAgger +\| no runs +\|", md)  # a padded table (analysis.tables.markdown)
    assert "0.45 [0.40, 0.50] (n=2)" in md and "not in study" in md


def test_the_committed_runs_give_a_sparse_figure_whose_missing_cells_are_no_runs(tmp_path):
    files = make(tmp_path, full=True)
    assert sorted(p.name for p in files) == sorted(FILES)
    table = pd.read_csv(tmp_path / "human_sweep.csv")
    four = table[(table.task == "minigrid-fourroom") & (table.steps == 2000)].set_index(["algo", "human"])
    assert four.loc[("pvp", "κ 0.5"), "planned"] == 5  # the plan of paper_figures/studies/human_study.py
    # every human x method x seed, TD3, and the second values x (PVP, HG-DAgger, IWR) x seed
    assert table[table.task == "highway"].planned.sum() == 9 * 4 * 3 + 1 + 6 * 3 * 3
    assert ((table.status == "no runs") == ((table.runs == 0) & (table.planned > 0))).all()
    runs = pd.read_csv(tmp_path / "human_sweep_runs.csv")
    assert runs.bound_source[runs.algo == "pvp"].notna().all()
    assert "CPU-hours" in (tmp_path / "human_sweep.md").read_text()


def test_the_quick_tier_trains_a_tiny_study_and_reports_it(quick_tier):
    out = quick_tier[0]  # ``python -m paper_figures --quick``, made once for the session (conftest)
    files = json.loads((out / "manifest.json").read_text())["human_sweep"]["files"]  # what its make() returned
    assert sorted(files) == sorted(FILES) and all((out / f).stat().st_size > 0 for f in files)
    runs = pd.read_csv(out / "human_sweep_runs.csv")
    assert len(runs) == 8 and set(runs.algo) == {"pvp", "hg-dagger"} and set(runs.human) == {"perfect", "κ 0.5"}
    pvp = runs[runs.algo == "pvp"]
    assert (pvp.bound_source == "analysis.bound.check on steps.csv").all()
    assert pvp.kappa_hat.notna().all() and (pvp.kappa_hat[pvp.human == "perfect"] == 0).all()  # measured, per run
    bound = pd.read_csv(out / "human_sweep_bound.csv")
    assert set(bound.human) == {"perfect", "κ 0.5"} and bound["ε̂ (measured)"].notna().all()
    # one batch of 4: each run counts its group's measured CPU time once over the 4
    assert pvp.cpu_hours.to_numpy() == pytest.approx(pvp.cpu_time.to_numpy() / 3600 / 4)
    assert (pvp.group_size == 4).all() and (pvp.cpu_time > 0).all()
    share = pd.read_csv(out / "human_sweep_share.csv")  # cut from each run's steps.csv: 10 windows, 2 seeds
    assert set(share.human) == {"perfect", "κ 0.5"} and (share.runs == 2).all() and len(share) == 2 * 2 * 10
    judged = pd.read_csv(out / "human_sweep_verdicts.csv")
    assert set(judged.human) == {"perfect", "κ 0.5"} and set(judged["PVP vs best baseline"]) <= {"better", "tied",
                                                                                                   "worse"}


def test_committed_runs_outside_the_plan_are_left_out_with_a_note_naming_them(tmp_path):
    from paper_figures.studies.human_study import stage_specs
    from pvp_hitl.sweeps.spec import expand

    specs = [spec for _, spec in stage_specs("highway", 0, ["pvp"])]
    planned = expand(specs[0])[0].id
    dirs = [tmp_path / planned, tmp_path / "pvp-highway-s0-de330750"]  # the second: a superseded bf16 run's id
    kept, notes = planned_dirs(dirs, specs)
    assert kept == [tmp_path / planned]
    assert notes == ["1 committed runs outside the plan left out (superseded): pvp-highway-s0-de330750"]
    assert planned_dirs(kept, specs) == (kept, [])
