"""Resume cross-checks eval.csv and best.pt against what the checkpoint holds (pvp_hitl.run.run_files)."""

import csv
import shutil

import pytest

from pvp_hitl.config import RunConfig
from pvp_hitl.run.trainer import resume, train


def small(steps=400) -> RunConfig:
    return RunConfig.from_dict({
        "task": "minigrid-empty", "algo": "pvp", "steps": steps, "seed": 0,
        "learner": {"batch_size": 32, "learning_starts": 20, "gradient_steps": 1, "buffer_size": 5000},
        "eval": {"every": 200, "episodes": 2}, "run": {"checkpoint_every": 100, "progress": False}})


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    run = tmp_path_factory.mktemp("finished") / "run"
    train(small(), run)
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
