"""The committed bench runs are found by their provenance.json, the teacher read from config.toml (issue 32)."""

import json

import pytest
import tomli_w

from paper_figures import bench_runs
from runlog.provenance import write_provenance

#: the 33 run directories bench_runs listed by hand until 306834b, per experiment and label
LISTED = {
    ("metadrive_pvp", "pvp bench 40K (idm-guard)"): 2, ("metadrive_pvp", "pvp bench 40K (ppo teacher)"): 1,
    ("metadrive_pvp", "pvp bench 40K (idm-guard v2)"): 4,
    ("metadrive_pvp", "pvp bench 40K (idm-guard v2, keyboard)"): 2,
    ("metadrive_pvp", "pvp bench 40K (idm-guard v2, release after 5)"): 2,
    ("learning", "pvp bench 10K"): 3, ("learning", "dqn bench 10K"): 3, ("learning", "pvp bench 30K"): 3,
    ("learning", "td3 bench 30K"): 3, ("learning", "td3 bench 300K"): 1, ("learning", "hg-dagger bench 30K"): 3,
    ("learning", "iwr bench 30K"): 3, ("learning", "haco bench 30K"): 3,
}


def test_the_committed_runs_are_globbed_from_their_provenance_files():
    runs = bench_runs.committed_runs()
    assert runs.groupby(["experiment", "label"]).size().to_dict() == LISTED
    assert set(bench_runs.metadrive_runs().teacher) == {"idm-guard", "ppo", "idm-guard v2", "idm-guard v2, keyboard",
                                                        "idm-guard v2, release after 5"}
    assert runs.date.is_monotonic_increasing  # in the order they were recorded


def _run(d, teacher_option=None, human=None, **provenance):
    d.mkdir(parents=True)
    cfg = {"task": "metadrive", "algo": "pvp", "seed": 3, "human": {"kind": "simulated", **(human or {})}}
    if teacher_option:
        cfg["task_options"] = {"teacher": teacher_option}
    (d / "config.toml").write_text(tomli_w.dumps(cfg))
    write_provenance(d, label="pvp bench 40K (x)", command="python bench/metadrive_pvp.py", commit="abc1234",
                     teacher="idm-guard", experiment="metadrive_pvp", date="2026-12-20T00:00:00+00:00", **provenance)


def test_the_teacher_is_config_tomls_then_the_recorded_default_with_version_and_device(tmp_path):
    _run(tmp_path / "a", teacher_option="ppo")
    _run(tmp_path / "b", human={"profile": "keyboard", "release_after": 5}, teacher_version="v2")
    runs = bench_runs.committed_runs(tmp_path).set_index("name")
    assert runs.loc["a", "teacher"] == "ppo"  # config.toml's task_options.teacher, not what provenance says
    assert runs.loc["b", "teacher"] == "idm-guard v2, keyboard, release after 5"
    assert runs.loc["b", "seed"] == 3 and runs.loc["b", "how"] == "python bench/metadrive_pvp.py (commit abc1234)"


def test_a_provenance_file_without_its_keys_is_refused_by_name(tmp_path):
    _run(tmp_path / "a")
    path = tmp_path / "a" / "provenance.json"
    path.write_text(json.dumps({k: v for k, v in json.loads(path.read_text()).items() if k != "teacher"}))
    with pytest.raises(ValueError, match=f"{path}: no teacher"):
        bench_runs.committed_runs(tmp_path)
