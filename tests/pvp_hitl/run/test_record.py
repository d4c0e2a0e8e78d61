"""A run's record (pvp_hitl/run/record.py): its counters, and its resume, which continues from a checkpoint or
refuses and never replaces rows it cannot continue."""

import csv
import shutil

import pandas as pd
import pytest
import torch

from pvp_hitl.cli import main as cli_main
from pvp_hitl.config import RunConfig
from pvp_hitl.run.record import RunRecord
from pvp_hitl.run.trainer import resume, train
from pvp_hitl.run.weights import load_weights_file
from runlog.manifest import UNSEALED


def small(steps=300, eval_every=0) -> RunConfig:
    return RunConfig.from_dict({
        "task": "minigrid-empty", "algo": "pvp", "steps": steps, "seed": 0,
        "learner": {"batch_size": 32, "learning_starts": 20, "gradient_steps": 1, "buffer_size": 5000},
        "eval": {"every": eval_every, "episodes": 2}, "run": {"checkpoint_every": 100, "progress": False}})


def _contents(run):
    return {p.name: p.read_bytes() for p in run.iterdir() if p.name in ("steps.csv", "eval.csv")}


def _refused(run, capsys, *extra):
    code = cli_main(["train", "--resume", str(run), *extra])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and str(run) in err, err
    return err


def test_resume_without_checkpoint_refuses_and_keeps_rows(tmp_path, capsys):
    run = tmp_path / "run"
    train(small(), run)
    for name in ("checkpoint.pt", "checkpoint.prev.pt", "summary.json"):
        (run / name).unlink()
    before = _contents(run)
    err = _refused(run, capsys, "--steps", "500")  # an extension, too, is refused rather than restarted
    assert "no checkpoint to resume from" in err and "steps.csv: 300" in err and "--out NEW_DIR" in err
    assert _contents(run) == before


def test_resume_refuses_to_replace_a_persons_own_logs_beside_a_valid_config(tmp_path, capsys):
    run = tmp_path / "mine"
    run.mkdir()
    small().save(run / "config.toml")
    (run / "steps.csv").write_text("time,reading\n1,42\n2,43\n")
    (run / "eval.csv").write_text("note\n")
    before = _contents(run)
    err = _refused(run, capsys)
    assert "steps.csv: 3" in err and "eval.csv: 1" in err
    assert _contents(run) == before


def test_resume_refuses_an_eval_log_that_is_not_this_runs_and_keeps_it(tmp_path, capsys):
    run, other = tmp_path / "run", tmp_path / "other"
    train(small(eval_every=100), run)
    train(small(eval_every=150), other)
    (run / "summary.json").unlink()
    (run / "eval.csv").write_bytes((other / "eval.csv").read_bytes())  # another run's evaluations
    before = _contents(run)
    err = _refused(run, capsys)
    assert "eval.csv" in err and "checkpoint.pt holds 6" in err and "the run cannot be resumed" in err
    assert _contents(run) == before


def test_resume_of_a_run_killed_before_its_first_step_starts_it(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    small(steps=100).save(run / "config.toml")
    (run / "eval.csv").write_text("")  # nothing logged yet: nothing a start would replace
    assert cli_main(["train", "--resume", str(run)]) == 0
    assert list(pd.read_csv(run / "steps.csv").step) == list(range(100))


def evaluated(steps=400) -> RunConfig:  # the edited-file tests' run: evaluations every 200 steps
    return small(steps, eval_every=200)


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    run = tmp_path_factory.mktemp("finished") / "run"
    train(evaluated(), run)
    return run


@pytest.fixture
def run(finished, tmp_path):
    copy = tmp_path / "run"
    shutil.copytree(finished, copy)
    return copy


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.reader(f))


def test_resume_refuses_a_deleted_eval_csv_and_changes_nothing(run):
    (run / "eval.csv").unlink()
    before = sorted(p.name for p in run.iterdir())
    with pytest.raises(ValueError, match=r"eval.csv is missing but .*checkpoint.pt holds 4 evaluation rows"):
        resume(run, steps=500)
    assert sorted(p.name for p in run.iterdir()) == before


def test_resume_refuses_an_edited_eval_row_unless_allowed(run, capsys):
    rows = _rows(run / "eval.csv")
    rows[2][2] = "0.99"
    with open(run / "eval.csv", "w", newline="") as f:
        csv.writer(f).writerows(rows)
    with pytest.raises(ValueError, match=r"eval.csv: line 3, column success_rate holds '0.99'"):
        resume(run, steps=500)
    summary = resume(run, steps=500, allow_edited=True)
    assert summary["total_steps"] == 500
    assert "warning: " in capsys.readouterr().err and _rows(run / "eval.csv")[2][2] == "0.99"


def test_resume_names_a_blank_line_in_eval_csv(run):
    lines = (run / "eval.csv").read_text().splitlines(keepends=True)
    (run / "eval.csv").write_text("".join(lines[:2] + ["\n"] + lines[2:]))
    with pytest.raises(ValueError, match=r"eval.csv: line 3 is blank"):
        resume(run, steps=500)


def test_resume_refuses_a_damaged_best_pt(run):
    data = bytearray((run / "best.pt").read_bytes())
    start = data.index(b"archive/data/0") + 100
    for i in range(42):
        data[start + 7 * i] ^= 0x40
    (run / "best.pt").write_bytes(bytes(data))
    with pytest.raises(ValueError, match=r"best.pt is corrupt"):
        resume(run, steps=500)


def test_an_extension_over_intact_files_seals_its_new_summary(run):
    summary = resume(run, steps=500)
    files = summary["files"]
    assert files["steps.csv"]["rows"] == 500 and files["eval.csv"]["rows"] == 6
    assert set(files) == {"config.toml", "steps.csv", "eval.csv", "weights.pt", "best.pt"} and summary["sha256"]


def test_a_run_records_the_cpu_of_each_segment_outside_its_seal(run, monkeypatch):
    from runlog.cpu import cpu_model
    from runlog.manifest import read_summary

    first = read_summary(run / "summary.json")
    assert first["cpus"] == [cpu_model()]
    monkeypatch.setattr("pvp_hitl.run.record.cpu_model", lambda: "Another CPU (family 6 model 143)")
    extended = resume(run, steps=500)  # the extension ran elsewhere: both named, in order; the seal ignores them
    assert extended["cpus"] == [cpu_model(), "Another CPU (family 6 model 143)"]
    assert read_summary(run / "summary.json")["cpus"] == extended["cpus"]
    assert "cpus" in UNSEALED


# -- the record's own phases, without a trainer --------------------------------------------------------------
def _row(step, split, success):
    return {"step": step, "split": split, "success_rate": success, "episodic_return": 0.0, "episodic_cost": 0.0,
            "route_completion": 0.0, "q_behavior": 0.0, "q_novice": 0.0}


def test_a_record_writes_best_pt_only_at_a_new_best_on_validation(tmp_path):
    record = RunRecord(small(), tmp_path, action_dim=None, loggers=False)
    record.open(resume=False)
    saved = []
    weights = lambda: saved.append(len(saved)) or {"w": torch.full((1,), float(len(saved)))}  # noqa: E731
    record.evaluated([_row(100, "val", 0.5), _row(100, "test", 0.0)], weights)
    record.evaluated([_row(200, "val", 0.5), _row(200, "test", 1.0)], weights)  # a tie on validation: not better
    record.evaluated([_row(300, "val", 0.9), _row(300, "test", 0.1)], weights)
    assert saved == [0, 1] and load_weights_file(tmp_path / "best.pt")[0]["w"].item() == 2.0
    assert [r["step"] for r in record.evals] == [100, 100, 200, 200, 300, 300]


def test_a_record_without_checkpoints_refuses_to_resume(tmp_path):
    record = RunRecord(small(), tmp_path, action_dim=None, loggers=False)
    with pytest.raises(ValueError, match="keeps no checkpoints"):
        record.open(resume=True)
    assert not record.checkpoint_due()


def test_cpu_time_counts_the_process_tree_and_a_run_resumed_from_before_it_says_mixed(run):
    import json

    from pvp_hitl.run.checkpoint import load_checkpoint, save_checkpoint

    before = json.loads((run / "summary.json").read_text())
    assert before["cpu_scope"] == "process tree" and before["cpu_time"] > 0  # runlog/cpu.py: children included
    state = load_checkpoint(run / "checkpoint.pt")
    counters = json.loads(state["counters"])
    del counters["cpu_scope"]  # a checkpoint written before cpu_time counted the descendants
    state["counters"] = json.dumps(counters)
    save_checkpoint(run / "checkpoint.pt", state)
    summary = resume(run, steps=500)
    assert summary["cpu_scope"] == "mixed" and summary["cpu_time"] > before["cpu_time"]
