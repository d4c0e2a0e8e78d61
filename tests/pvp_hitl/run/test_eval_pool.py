"""Evaluations in worker processes (``eval.workers``; pvp_hitl/run/eval_pool.py): the same rows, the same
``best.pt`` and summary as evaluations in the training process, and a resume that sees every evaluation."""

import json

import pandas as pd
import pytest
import torch

from pvp_hitl.config import RunConfig
from pvp_hitl.run.trainer import TIMING_KEYS, train

BASE = {"task": "minigrid-empty", "algo": "pvp", "steps": 400, "seed": 1,
        "learner": {"batch_size": 32, "learning_starts": 20, "gradient_steps": 1},
        "eval": {"every": 100, "episodes": 3}, "run": {"progress": False, "checkpoint_every": 150}}


def _cfg(workers):
    return RunConfig.from_dict({**BASE, "eval": {**BASE["eval"], "workers": workers}})


def _untimed(path):
    """The summary without timings, its seal and config.toml's digest (the two configs differ in eval.workers)."""
    s = json.loads((path / "summary.json").read_text())
    s["files"].pop("config.toml")
    return {k: v for k, v in s.items() if k not in (*TIMING_KEYS, "sha256")}


def _weights(path):
    return torch.load(path, weights_only=True)


def test_worker_evaluations_write_the_rows_best_and_summary_of_in_process_ones(tmp_path):
    train(_cfg(0), tmp_path / "inline")
    train(_cfg(2), tmp_path / "pool")
    a, b = tmp_path / "inline", tmp_path / "pool"
    pd.testing.assert_frame_equal(pd.read_csv(a / "eval.csv"), pd.read_csv(b / "eval.csv"))
    assert len(pd.read_csv(a / "eval.csv")) == 2 * 4  # evaluations at 100, 200, 300 and the end
    wa, wb = _weights(a / "best.pt"), _weights(b / "best.pt")
    assert wa.keys() == wb.keys() and all(torch.equal(wa[k], wb[k]) for k in wa)
    assert _untimed(a) == _untimed(b)
    assert pd.read_csv(a / "steps.csv").equals(pd.read_csv(b / "steps.csv"))


def test_a_checkpoint_of_a_pool_run_holds_every_evaluation_up_to_its_step(tmp_path):
    from pvp_hitl.run.checkpoint import load_checkpoint

    train(_cfg(1), tmp_path / "r")
    state = load_checkpoint(tmp_path / "r" / "checkpoint.prev.pt")  # the last one before the end
    step, ckpt_evals = json.loads(state["counters"])["step"], json.loads(state["evals"])
    evals = pd.read_csv(tmp_path / "r" / "eval.csv")
    assert 200 <= step < 400
    assert [(r["step"], r["split"]) for r in ckpt_evals] == \
        [(int(s), p) for s, p in zip(evals.step, evals.split, strict=True) if s <= step]
    assert json.loads(state["counters"])["evaluations"] == len(ckpt_evals) // 2  # a resume goes on counting


@pytest.mark.parametrize("workers", [0, 1])
def test_the_summary_counts_the_evaluations_and_the_wall_seconds_they_took_where_they_ran(tmp_path, workers):
    summary = train(_cfg(workers), tmp_path / "r")
    assert summary["evaluations"] == 4  # at 100, 200, 300 and the end
    assert 0 < summary["eval_wall_time"] < summary["wall_time"] * (1 if workers == 0 else 4)


def test_the_summary_reports_the_papers_best_on_test_beside_the_val_selected_score(tmp_path):
    summary = train(_cfg(0), tmp_path / "r")
    evals = pd.read_csv(tmp_path / "r" / "eval.csv")
    test = evals[evals.split == "test"]
    assert summary["best_on_test"]["optimistic"] is True and summary["best_on_test"]["selected_on"] == "test"
    assert summary["best_on_test"]["success_rate"] == pytest.approx(test.success_rate.max())
    assert summary["best_on_test"]["success_rate"] >= summary["best_eval"]["success_rate"]


def test_a_bad_worker_count_is_named():
    from pvp_hitl.validation import validate_config

    with pytest.raises(ValueError, match="eval.workers"):
        validate_config(RunConfig.from_dict({**BASE, "eval": {"workers": -1}}))
