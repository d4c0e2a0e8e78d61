"""bench/_common.py: a finished bench run says how it was made (provenance, issue 32); the table printer."""

import sys
from pathlib import Path

import pytest
import tomli_w

from bench._common import record_provenance, teacher_of  # by package path: the root is on pytest's pythonpath
from pvp_hitl.config import RunConfig
from pvp_hitl.run.trainer import train
from runlog.provenance import read_provenance

ROOT = Path(__file__).resolve().parents[2]


def test_a_finished_run_records_its_command_commit_human_and_teacher(tmp_path, monkeypatch):
    out = tmp_path / "run"
    train(RunConfig.from_dict({"task": "minigrid-empty", "algo": "pvp", "steps": 60, "seed": 0,
                               "human": {"kappa": 0.1}, "learner": {"learning_starts": 20, "batch_size": 16},
                               "eval": {"every": 0, "episodes": 1}, "run": {"progress": False}}), out)
    monkeypatch.setattr(sys, "argv", [str(ROOT / "bench" / "experiments" / "learning.py"), "minigrid", "1"])
    record_provenance(out, label="pvp bench {commit}", experiment="learning", suite="minigrid")
    p = read_provenance(out)
    assert p["command"] == "python bench/experiments/learning.py minigrid 1"
    assert p["teacher"] == "ShortestPathExpert" and p["human"]["kappa"] == 0.1
    assert p["label"] == f"pvp bench {p['commit']}" and p["commit"] != "unknown" and p["suite"] == "minigrid"


def test_metadrives_teacher_is_its_option_or_the_options_default_without_building_the_task(tmp_path):
    (tmp_path / "config.toml").write_text(tomli_w.dumps({"task": "metadrive", "algo": "pvp"}))
    assert teacher_of(tmp_path) == "idm-guard"
    (tmp_path / "config.toml").write_text(tomli_w.dumps({"task": "metadrive", "task_options": {"teacher": "ppo"}}))
    assert teacher_of(tmp_path) == "ppo"


def test_print_rows_aligns_the_first_column_left_and_the_others_right_at_their_widths(capsys):
    from bench._common import print_rows

    print_rows("Title", [("case", 6), ("MiB", 5)], [("a", "1.5"), ("longer", "12.0")])
    assert capsys.readouterr().out == "\nTitle\ncase     MiB\na        1.5\nlonger  12.0\n"
    with pytest.raises(ValueError):  # a row with a cell too few
        print_rows("T", [("case", 6), ("MiB", 5)], [("a",)])
