"""Fix 8 of issue 15: Table 1's missing rows — SAC-Lag as a flag on the SAC learner (a learned
Lagrange multiplier on a safety-cost critic); SB3's SAC / PPO and the expert alone as ordinary runs are
tests/pvp_hitl/run/test_external.py."""

import torch

from pvp_hitl.config import LearnerConfig
from pvp_hitl.learners import losses
from pvp_hitl.learners.buffers import Batch
from pvp_hitl.learners.sac import SACLearner
from pvp_hitl.learners.variants import resolve_learner_config, variant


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
