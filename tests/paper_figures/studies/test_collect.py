"""paper_figures/studies/collect.py: a study's finished runs into the committed results, and back."""

import json

import pandas as pd
import pytest

from paper_figures.human_share import FILE, WINDOWS
from paper_figures.studies import collect as co
from pvp_hitl.sweeps import driver
from pvp_hitl.sweeps.index import Index
from pvp_hitl.sweeps.spec import expand

# two tiny real runs: a PVP one (its bound is computed) and an HG-DAgger one
SPEC = {"batch": 1, "base": {"task": "minigrid-tworoom", "steps": 60, "learner": {"gradient_steps": 1},
                             "eval": {"every": 0, "episodes": 1}},
        "axes": {"seed": [0], "algo": ["pvp", "hg-dagger"]}}


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    driver.run(SPEC, out, workers=1, progress=False)
    (out / "README.txt").write_text("stage 0: 2 runs\n")
    return out


def test_collect_copies_each_finished_runs_small_files_and_a_pvp_runs_bound_then_changes_nothing(study, tmp_path):
    runs = expand(SPEC)
    pvp, dagger = (r.id for r in runs)
    results = tmp_path / "results"
    report = co.collect(runs, study, results)
    assert sorted(report["copied"]) == sorted([pvp, dagger]) and report["unfinished"] == []
    assert sorted(p.name for p in (results / "runs" / pvp).iterdir()) == sorted(["bound.json", co.SHARE,
                                                                                   *co.SMALL_FILES])
    assert sorted(p.name for p in (results / "runs" / dagger).iterdir()) == sorted([co.SHARE, *co.SMALL_FILES])
    assert "tight" in json.loads((results / "runs" / pvp / "bound.json").read_text())
    assert co.SHARE == FILE
    share = pd.read_csv(results / "runs" / dagger / co.SHARE)
    assert len(share) == WINDOWS and share.step_end.iloc[-1] == 60  # the run's 60 steps
    assert (results / "README.txt").read_text() == "stage 0: 2 runs\n"
    assert co.collect(runs, study, results)["copied"] == []  # the second time: nothing new


def test_collect_leaves_out_an_unfinished_run_and_a_run_outside_the_plan(study, tmp_path):
    runs = expand(SPEC)
    stopped = tmp_path / "study"
    (stopped / "runs" / runs[0].id).mkdir(parents=True)
    (stopped / "runs" / runs[0].id / "steps.csv").write_text("step\n0\n")  # a run killed before its summary
    report = co.collect(runs, stopped, tmp_path / "results", bound=False)
    assert report == {"copied": [], "unfinished": [runs[0].id, runs[1].id]}
    assert co.collect(runs[1:], study, tmp_path / "results")["copied"] == [runs[1].id]
    assert [p.name for p in (tmp_path / "results" / "runs").iterdir()] == [runs[1].id]  # only the plan's


def test_collect_from_two_directories_takes_each_run_from_the_one_that_finished_it_and_joins_their_readmes(
        study, tmp_path):
    import shutil

    runs = expand(SPEC)
    main, second = tmp_path / "main", tmp_path / "second"  # the HG-DAgger run finished in the second only
    for d, run in ((main, runs[0]), (second, runs[1])):
        shutil.copytree(study / "runs" / run.id, d / "runs" / run.id)
    (main / "runs" / runs[1].id).mkdir()  # started here, never finished
    (main / "README.txt").write_text("stage 0 (pvp)\n")
    (second / "README.txt").write_text("stage 0 (hg-dagger)\n")
    results = tmp_path / "results"
    report = co.collect(runs, [main, second], results, bound=False)
    assert sorted(report["copied"]) == sorted(r.id for r in runs) and report["unfinished"] == []
    assert (results / "runs" / runs[1].id / "summary.json").read_bytes() == (
        second / "runs" / runs[1].id / "summary.json").read_bytes()
    assert (results / "README.txt").read_text() == "stage 0 (pvp)\n\n# second/README.txt\nstage 0 (hg-dagger)\n"
    assert co.collect(runs, [main], tmp_path / "one", bound=False)["unfinished"] == [runs[1].id]


def test_the_collect_command_refuses_a_missing_study_directory_and_adopt_into_two(tmp_path, capsys):
    with pytest.raises(SystemExit):
        co.main(["minigrid", str(tmp_path), str(tmp_path / "nowhere"), str(tmp_path / "results")])
    assert "nowhere" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        co.main(["minigrid", str(tmp_path), str(tmp_path), str(tmp_path / "results"), "--adopt"])
    assert "got 2" in capsys.readouterr().err


def test_an_adopted_study_skips_its_committed_runs_and_trains_nothing(study, tmp_path):
    runs = expand(SPEC)
    results = tmp_path / "results"
    co.collect(runs, study, results)
    fresh = tmp_path / "fresh"  # a new machine: the study directory is gone, the committed results are there
    report = co.adopt(runs, results, fresh)
    assert sorted(report["adopted"]) == sorted(r.id for r in runs) and report["missing"] == []
    assert (fresh / "README.txt").read_text() == "stage 0: 2 runs\n"
    driver.run(SPEC, fresh, workers=1, progress=False)
    index = Index(fresh / "index.sqlite", readonly=True)
    assert {i: row["status"] for i, row in index.rows().items()} == {r.id: "done" for r in runs}
    index.close()
    assert not any((fresh / "runs" / r.id / "steps.csv").exists() for r in runs)  # adopted, not retrained
    assert co.adopt(runs, results, fresh) == {"adopted": [], "kept": [r.id for r in runs], "missing": []}


def test_regenerate_puts_back_an_adopted_runs_log_only_where_it_is_the_runs_own_by_its_seal(study, tmp_path):
    runs = expand(SPEC)
    results = tmp_path / "results"
    co.collect(runs, study, results)
    fresh = tmp_path / "fresh"
    co.adopt(runs, results, fresh)  # no steps.csv: the logs stayed on the machine that trained them
    pvp, dagger = (fresh / "runs" / r.id for r in runs)
    summary = json.loads((dagger / "summary.json").read_text())  # a false claim: another log's digest, re-sealed
    summary["files"]["steps.csv"]["sha256"] = "0" * 64
    from runlog.manifest import summary_seal

    summary["sha256"] = summary_seal(summary)
    (dagger / "summary.json").write_text(json.dumps(summary))
    report = co.regenerate(runs, fresh, tmp_path / "scratch")
    assert report == {"regenerated": [runs[0].id], "differs": [runs[1].id], "failed": [], "complete": []}
    assert (pvp / "steps.csv").read_bytes() == (study / "runs" / runs[0].id / "steps.csv").read_bytes()
    assert not (dagger / "steps.csv").exists()  # made again in the scratch directory, not put back
    assert (tmp_path / "scratch" / runs[1].id / "steps.csv").exists()
    readme = (fresh / "README.txt").read_text()
    assert f"{runs[0].id}: steps.csv regenerated by collect.py --regenerate" in readme and runs[1].id not in readme
    again = co.regenerate(runs, fresh, tmp_path / "scratch")  # the second time: the scratch run is only compared
    assert again == {"regenerated": [], "differs": [runs[1].id], "failed": [], "complete": [runs[0].id]}


def test_regenerate_names_a_run_it_cannot_make_again_and_goes_on_with_the_others(study, tmp_path, capsys):
    runs = expand(SPEC)
    results = tmp_path / "results"
    co.collect(runs, study, results)
    fresh = tmp_path / "fresh"
    co.adopt(runs, results, fresh)
    with open(fresh / "runs" / runs[0].id / "eval.csv", "a") as f:
        f.write("2000,test,1.0,0,0,1,nan,nan\n")  # edited after the run: not a claim to make again
    report = co.regenerate(runs, fresh, tmp_path / "scratch")
    assert report["failed"] == [runs[0].id] and report["regenerated"] == [runs[1].id]
    assert f"{runs[0].id}: not regenerated: " in capsys.readouterr().err
    assert not (tmp_path / "scratch" / runs[0].id).exists()


def test_adopt_never_overwrites_a_run_the_study_directory_holds_and_reports_what_is_not_committed(study, tmp_path):
    runs = expand(SPEC)
    fresh = tmp_path / "fresh"
    (fresh / "runs" / runs[0].id).mkdir(parents=True)
    (fresh / "runs" / runs[0].id / "steps.csv").write_text("step\n0\n")  # a stopped run of this machine
    report = co.adopt(runs, tmp_path / "nothing-committed", fresh)
    assert report == {"adopted": [], "kept": [runs[0].id], "missing": [runs[1].id]}
    assert (fresh / "runs" / runs[0].id / "steps.csv").read_text() == "step\n0\n"


def test_the_plans_are_the_study_scripts_run_ids_and_an_unknown_study_is_named():
    from paper_figures.studies import human_study, metadrive_table1

    assert [r.id for r in co.plan("minigrid")] == [r.id for s in human_study.all_specs(["minigrid"]) for r in expand(s)]
    assert len(co.plan("metadrive")) == sum(len(expand(s)) for s in metadrive_table1.all_specs())
    with pytest.raises(ValueError, match="'atari'"):
        co.plan("atari")
