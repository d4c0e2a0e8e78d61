"""The seal of a run's files (runlog.manifest): written with the summary, checked by every reader, no torch."""

import csv
import json

import pytest

from runlog.manifest import EditedRunError, read_summary, seal, verify_logs

CONFIG = 'task = "minigrid-empty"\nsteps = 4\n\n[human]\nkappa = 0.1\n'
EVAL = "step,split,success_rate\n4,val,0.5\n4,test,0.25\n"


def _run(tmp_path, *, sealed=True):
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.toml").write_text(CONFIG)
    (run / "steps.csv").write_text("step,episode,intervene\n0,0,1\n1,0,0\n2,1,1\n3,1,0\n")
    (run / "eval.csv").write_text(EVAL)
    summary = {"total_steps": 4, "intervention_rate": 0.5, "wall_time": 1.0}
    if sealed:
        summary = seal(summary, run, {"weights.pt": "ab" * 32})
    (run / "summary.json").write_text(json.dumps(summary, indent=2))
    return run


def _record(run, rows=4, config=None):
    from runlog.manifest import prefix_digest

    return {"source": str(run / "checkpoint.pt"), "config": config or {"task": "minigrid-empty", "steps": 4,
                                                                        "human": {"kappa": 0.1}},
            "steps.csv": {"rows": rows, "sha256": prefix_digest(run / "steps.csv", rows)[1]},
            "evals": [{"step": 4, "split": "val", "success_rate": 0.5}, {"step": 4, "split": "test",
                                                                         "success_rate": 0.25}]}


def test_a_sealed_summary_reads_back_but_an_edited_one_is_refused(tmp_path):
    run = _run(tmp_path)
    summary = read_summary(run / "summary.json")
    assert summary["files"]["steps.csv"]["rows"] == 4 and summary["files"]["weights.pt"]["tensors_sha256"]
    summary["wall_time"] = 99.0  # the timings are outside the seal: identical runs seal alike
    (run / "summary.json").write_text(json.dumps(summary))
    assert read_summary(run / "summary.json")["wall_time"] == 99.0
    summary["intervention_rate"] = 0.001
    (run / "summary.json").write_text(json.dumps(summary))
    with pytest.raises(EditedRunError, match=r"summary.json was edited"):
        read_summary(run / "summary.json")


def test_an_edited_row_or_config_of_a_sealed_run_is_refused_naming_the_file(tmp_path):
    run = _run(tmp_path)
    summary = read_summary(run / "summary.json")
    assert verify_logs(run, summary=summary).source == "summary.json"
    (run / "steps.csv").write_text((run / "steps.csv").read_text().replace("1,0,0", "1,0,1"))
    with pytest.raises(EditedRunError, match=r"steps.csv differs from what the run wrote.*summary.json records"):
        verify_logs(run, summary=summary)
    checked = verify_logs(run, summary=summary, allow_edited=True)
    assert len(checked.warnings) == 1 and "--allow-edited" in checked.warnings[0]
    (run / "config.toml").write_text(CONFIG.replace("0.1", "0.9"))
    with pytest.raises(EditedRunError, match=r"config.toml differs .* \(and 1 more\)"):
        verify_logs(run, summary=summary)


def test_a_cut_log_of_a_sealed_run_is_refused_with_its_row_counts(tmp_path):
    run = _run(tmp_path)
    (run / "steps.csv").write_text("step,episode,intervene\n0,0,1\n")
    with pytest.raises(EditedRunError, match=r"holds 1 rows but summary.json records 4: the file was cut"):
        verify_logs(run, summary=read_summary(run / "summary.json"))


def test_a_killed_run_is_checked_against_its_checkpoint_record(tmp_path):
    run = _run(tmp_path, sealed=False)
    (run / "summary.json").unlink()
    assert verify_logs(run, record=lambda d: _record(d)).source.endswith("checkpoint.pt")
    later = verify_logs(run, record=lambda d: _record(d, rows=3))  # a row after the last checkpoint
    assert later.warnings == [f"rows 3..3 of {run / 'steps.csv'} were written after {run / 'checkpoint.pt'}: "
                              "unverified"]
    with pytest.raises(EditedRunError, match=r"holds 4 rows but .*checkpoint.pt holds 9 steps: the log was cut"):
        verify_logs(run, record=lambda d: {**_record(d), "steps.csv": {"rows": 9, "sha256": None}})
    changed = _record(run, config={"task": "minigrid-empty", "steps": 4, "human": {"kappa": 0.5}})
    with pytest.raises(EditedRunError, match=r"config.toml differs .*human.kappa: 0.1 in the file, 0.5 in"):
        verify_logs(run, record=lambda d: changed)


def test_an_eval_log_that_differs_from_the_checkpoint_names_the_line_and_column(tmp_path):
    run = _run(tmp_path, sealed=False)
    (run / "summary.json").unlink()
    rows = list(csv.reader((run / "eval.csv").open()))
    rows[2][2] = "0.75"
    with (run / "eval.csv").open("w", newline="") as f:
        csv.writer(f).writerows(rows)
    with pytest.raises(EditedRunError, match=r"eval.csv: line 3, column success_rate holds '0.75'"):
        verify_logs(run, record=lambda d: _record(d))
    (run / "eval.csv").write_text(EVAL.replace("4,val", "\n4,val"))
    with pytest.raises(EditedRunError, match=r"eval.csv: line 2 is blank"):
        verify_logs(run, record=lambda d: _record(d))
    (run / "eval.csv").unlink()
    with pytest.raises(EditedRunError, match=r"eval.csv is missing but .*checkpoint.pt holds 2 evaluation rows"):
        verify_logs(run, record=lambda d: _record(d))


def test_a_run_with_nothing_recorded_is_said_to_be_unverifiable(tmp_path):
    run = _run(tmp_path, sealed=False)
    checked = verify_logs(run, summary=read_summary(run / "summary.json"))
    assert checked.source == "" and checked.warnings == [
        f"{run}: summary.json is not sealed (an earlier version wrote it), and its checkpoint is not read here "
        "(no torch): config.toml, steps.csv, eval.csv cannot be verified"]
