"""provenance.json (runlog/provenance.py): written atomically beside a run's files, read back whole."""

import json
import re
from pathlib import Path

import pytest

from runlog.provenance import REQUIRED, git_commit, read_provenance, write_provenance


def test_a_provenance_round_trips_and_takes_the_human_from_config_toml(tmp_path):
    (tmp_path / "config.toml").write_text('task = "highway"\n[human]\nkappa = 0.2\nprofile = "keyboard"\n')
    path = write_provenance(tmp_path, label="pvp bench 30K", command="python bench/experiments/learning.py highway",
                            commit="abc1234", teacher="LaneChangeExpert", experiment="learning")
    record = read_provenance(tmp_path)
    assert path == tmp_path / "provenance.json" and set(REQUIRED) <= set(record)
    assert record["human"] == {"kappa": 0.2, "profile": "keyboard"} and record["experiment"] == "learning"
    assert json.loads(path.read_text()) == record and not list(tmp_path.glob("*.tmp"))


def test_a_provenance_without_a_required_key_names_the_file_and_the_key(tmp_path):
    (tmp_path / "provenance.json").write_text(json.dumps({"label": "x", "command": "y", "commit": "z", "human": {}}))
    with pytest.raises(ValueError, match="provenance.json: no teacher"):
        read_provenance(tmp_path)


def test_the_commit_is_the_short_head_or_unknown_outside_git(tmp_path):
    assert git_commit(tmp_path) == "unknown"
    assert re.fullmatch(r"[0-9a-f]{7,}(\+dirty)?", git_commit(Path(__file__).resolve().parents[2]))
