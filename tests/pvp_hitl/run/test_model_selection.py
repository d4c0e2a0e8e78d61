"""Fix 6 of issue 15: model selection on validation seeds disjoint from train and test; eval.csv
names the split of each row; best_eval is chosen on validation and reports its test score; best.pt
holds the selected weights."""

import pandas as pd
import pytest
import torch

from pvp_hitl.config import RunConfig
from pvp_hitl.run.evaluation import select_best, split_seeds
from pvp_hitl.run.trainer import train
from pvp_hitl.tasks import task_class

TASKS = ("minigrid-tworoom", "minigrid-empty", "highway", "metadrive")


@pytest.mark.parametrize("task_id", TASKS)
def test_validation_seeds_are_disjoint_from_train_and_test(task_id):
    cls = task_class(task_id)
    val = set(cls.val_seeds)
    assert len(val) >= 50
    assert not val & set(cls.test_seeds)
    assert not val & set(cls.train_seeds)


def test_best_is_chosen_on_validation_and_reports_that_steps_test_score():
    rows = [{"step": 1, "split": "val", "success_rate": 0.2, "episodic_return": 0.0},
            {"step": 1, "split": "test", "success_rate": 0.9, "episodic_return": 5.0},
            {"step": 2, "split": "val", "success_rate": 0.6, "episodic_return": 1.0},
            {"step": 2, "split": "test", "success_rate": 0.4, "episodic_return": 2.0}]
    for r in rows:
        r.update(episodic_cost=0.0, route_completion=0.0)
    best = select_best(rows)
    assert best["step"] == 2 and best["selected_on"] == "val"
    assert best["success_rate"] == 0.4  # the test score at the validation-selected step, not max over test (0.9)
    assert best["val"]["success_rate"] == 0.6


def test_split_seeds_rejects_train():
    with pytest.raises(ValueError, match="split"):
        split_seeds(task_class("minigrid-empty")(), "train")


def test_run_logs_both_splits_and_saves_the_validation_selected_weights(tmp_path):
    cfg = RunConfig.from_dict({"task": "minigrid-empty", "algo": "pvp", "steps": 300, "seed": 0,
                               "learner": {"batch_size": 32, "learning_starts": 20, "gradient_steps": 2},
                               "eval": {"every": 100, "episodes": 3}, "run": {"progress": False}})
    summary = train(cfg, tmp_path / "run")
    evals = pd.read_csv(tmp_path / "run" / "eval.csv")
    assert list(evals.split) == ["val", "test"] * 3
    val = evals[evals.split == "val"]
    # the first of the best validation rows (ties: the earliest)
    key = list(zip(val.success_rate, val.episodic_return, strict=True))
    step = int(val.step.iloc[key.index(max(key))])
    assert summary["best_eval"]["step"] == step and summary["best_eval"]["selected_on"] == "val"
    test_at = evals[(evals.split == "test") & (evals.step == step)].iloc[0]
    assert summary["best_eval"]["success_rate"] == test_at.success_rate
    assert summary["final_eval"]["success_rate"] == evals[evals.split == "test"].iloc[-1].success_rate
    best = torch.load(tmp_path / "run" / "best.pt", weights_only=True)
    final = torch.load(tmp_path / "run" / "weights.pt", weights_only=True)
    assert set(best) == set(final)
    if step == 300:
        assert all(torch.equal(best[k], final[k]) for k in best)
