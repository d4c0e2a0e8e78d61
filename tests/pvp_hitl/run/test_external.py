"""Runs our loop does not train (pvp_hitl/run/external.py): SB3's SAC / PPO and the expert alone (Table 1's RL and
"Human Demo." rows, fix 8 of issue 15) write ordinary run directories through the run record, without checkpoints."""

import json
import tempfile

import pandas as pd
import pytest
import torch

from pvp_hitl.config import RunConfig
from pvp_hitl.run.trainer import resume, train


def _cfg(algo, steps=60):
    return RunConfig.from_dict({"task": "minigrid-empty", "algo": algo, "steps": steps, "seed": 0,
                                "human": {"epsilon": 0.0, "kappa": 0.0},
                                "eval": {"every": 30, "episodes": 2}, "run": {"progress": False}})


def _assert_ordinary_run(out, steps):
    assert {"config.toml", "steps.csv", "eval.csv", "summary.json", "weights.pt", "best.pt"} <= \
        {p.name for p in out.iterdir()}
    assert len(pd.read_csv(out / "steps.csv")) == steps
    assert set(pd.read_csv(out / "eval.csv").split) == {"val", "test"}
    summary = json.loads((out / "summary.json").read_text())
    assert summary["best_eval"]["selected_on"] == "val" and summary["total_steps"] == steps
    torch.load(out / "weights.pt", weights_only=True)
    return summary


def test_expert_alone_is_an_ordinary_run_of_demonstrations_and_its_evaluation(tmp_path):
    train(_cfg("expert"), tmp_path / "run")
    summary = _assert_ordinary_run(tmp_path / "run", 60)
    assert summary["intervention_rate"] == 1.0  # the expert drives every training step
    assert summary["final_eval"]["success_rate"] == 1.0  # the shortest-path expert solves every test layout


def test_ppo_through_sb3_writes_an_ordinary_run_and_reruns_on_resume(tmp_path):
    out = tmp_path / "run"
    train(_cfg("ppo"), out)
    first = _assert_ordinary_run(out, 60)
    assert first["human_steps"] == 0
    again = resume(out)
    assert again["final_eval"] == first["final_eval"]  # deterministic on CPU


def test_an_sb3_run_writes_nothing_outside_its_run_directory(tmp_path, monkeypatch):
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))  # where SB3's default logger makes SB3-<time>/
    monkeypatch.delenv("SB3_LOGDIR", raising=False)
    train(_cfg("ppo", steps=30), tmp_path / "run")
    assert list(scratch.iterdir()) == []


def test_sb3_sac_on_a_discrete_task_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="needs a continuous action space"):
        train(_cfg("sac"), tmp_path / "run")


def test_sb3_runs_count_training_crash_events_as_onsets_of_cost(tmp_path):
    cfg = RunConfig.from_dict({"task": "highway", "algo": "sac", "steps": 150, "seed": 0,
                               "task_options": {"vehicles_count": 10},
                               "eval": {"every": 0, "episodes": 1}, "run": {"progress": False}})
    out = tmp_path / "run"
    summary = train(cfg, out)
    steps = pd.read_csv(out / "steps.csv")
    hit = steps["cost"] > 0
    onsets = hit & ~(hit.shift(1, fill_value=False) & (steps["episode"] == steps["episode"].shift(1)))
    assert summary["crash_events"] == int(onsets.sum()) > 0  # random actions before learning_starts crash
    assert summary["total_safety_cost"] == float(steps["cost"].sum())


def test_an_external_run_keeps_no_checkpoint_and_a_rerun_starts_over(tmp_path):
    out = tmp_path / "run"
    first = train(_cfg("expert"), out)
    (out / "steps.csv").write_text("a run's rows the rerun replaces\n")
    again = resume(out)  # no checkpoints: run again from the start, the same run
    assert not (out / "checkpoint.pt").exists() and again["sha256"] == first["sha256"]
    assert isinstance(again["cpu_time"], float) and "max_episode_steps" not in again
