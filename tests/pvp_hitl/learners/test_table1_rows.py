"""Fix 8 of issue 15: Table 1's missing rows — SAC-Lag as a flag on the SAC learner (a learned
Lagrange multiplier on a safety-cost critic), SB3's SAC / PPO and the expert alone as ordinary runs."""

import json

import pandas as pd
import pytest
import torch

from pvp_hitl.config import LearnerConfig, RunConfig
from pvp_hitl.learners import losses
from pvp_hitl.learners.buffers import Batch
from pvp_hitl.learners.sac import SACLearner
from pvp_hitl.learners.variants import resolve_learner_config, variant
from pvp_hitl.run.trainer import resume, train


def _sac_lag(limit):
    v = variant("sac-lag", discrete=False)
    cfg = resolve_learner_config(LearnerConfig(hidden=[8], cost_limit=limit, lagrange_lr=0.1), v)
    return SACLearner(obs_dim=2, act_dim=1, cfg=cfg, variant=v, seed=0)


def _batch(cost):
    return Batch(obs=torch.ones(4, 2), next_obs=torch.ones(4, 2), action_novice=torch.zeros(4, 1),
                 action_human=torch.zeros(4, 1), action=torch.zeros(4, 1), reward=torch.zeros(4), done=torch.zeros(4),
                 intervene=torch.zeros(4), takeover_start=torch.zeros(4), cost=torch.full((4,), cost))


def test_sac_lag_is_sac_with_a_safety_cost_critic_on_the_task_reward():
    v = variant("sac-lag", discrete=False)
    assert (v.base, v.reward, v.human, v.cost_signal, v.lagrangian) == ("sac", True, False, "safety", True)


def test_lagrange_loss_raises_lambda_above_the_limit_and_lowers_it_below():
    log_lam = torch.zeros(1, requires_grad=True)
    losses.lagrange_loss(log_lam, torch.tensor([2.0, 4.0]), limit=1.0).backward()
    assert log_lam.grad.item() < 0  # descending the loss raises λ
    log_lam.grad = None
    losses.lagrange_loss(log_lam, torch.tensor([0.0]), limit=1.0).backward()
    assert log_lam.grad.item() > 0


def test_sac_lag_learns_its_multiplier_from_the_cost_critic():
    over, under = _sac_lag(limit=-10.0), _sac_lag(limit=10.0)  # Q^C ≈ 0 at the start
    for _ in range(3):
        over.update(_batch(1.0))
        under.update(_batch(1.0))
    assert over.lagrange.item() > 1.0 > under.lagrange.item()
    assert "log_lagrange" in over.state_dict() and "log_lagrange" in over.weights()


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
