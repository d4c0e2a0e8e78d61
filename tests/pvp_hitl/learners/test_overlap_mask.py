"""Fix 1 of issue 15: where the human's action equals the novice's on an intervened step, the PV
loss keeps only the +B term (the official PVP code's (a_h ≠ a_n) mask), in every learner."""

import pytest
import torch

from pvp_hitl.config import LearnerConfig
from pvp_hitl.learners import losses
from pvp_hitl.learners.buffers import Batch
from pvp_hitl.learners.dqn import DQNLearner
from pvp_hitl.learners.sac import SACLearner
from pvp_hitl.learners.td3 import TD3Learner
from pvp_hitl.learners.variants import resolve_learner_config, variant


def test_actions_differ_is_exact_equality_per_row():
    assert losses.actions_differ(torch.tensor([1, 2]), torch.tensor([1, 0])).tolist() == [0.0, 1.0]
    a_h = torch.tensor([[0.5, -0.25], [0.5, -0.25]])
    a_n = torch.tensor([[0.5, -0.25], [0.5, -0.2500001]])
    assert losses.actions_differ(a_h, a_n).tolist() == [0.0, 1.0]


def test_proxy_value_loss_drops_the_novice_term_where_the_actions_agree():
    q_h, q_n, i = torch.tensor([0.25, 0.25]), torch.tensor([0.25, -0.5]), torch.tensor([1.0, 1.0])
    got = losses.proxy_value_loss(q_h, q_n, i, 1.0, 2, torch.tensor([0.0, 1.0]))
    assert got.item() == pytest.approx(((0.25 - 1) ** 2 + (0.25 - 1) ** 2 + (-0.5 + 1) ** 2) / 2)


def test_dqn_pv_term_on_an_overlapping_takeover_pulls_q_up_not_to_zero():
    v = variant("pvp", discrete=True)
    learner = DQNLearner((7, 7, 3), 3, resolve_learner_config(LearnerConfig(), v), v, seed=0, total_steps=10)
    with torch.no_grad():
        learner.q.head.weight.zero_()
        learner.q.head.bias.copy_(torch.tensor([0.5, -1.0, 2.0]))
    zeros = torch.zeros((1, 7, 7, 3), dtype=torch.uint8)
    b = Batch(obs=zeros, next_obs=zeros, action_novice=torch.tensor([0]), action_human=torch.tensor([0]),
              action=torch.tensor([0]), reward=torch.zeros(1), done=torch.zeros(1), intervene=torch.ones(1),
              takeover_start=torch.ones(1))
    assert learner.loss(b)[1]["pv"].item() == pytest.approx((0.5 - 1) ** 2)  # not (0.5-1)² + (0.5+1)²


def _continuous_overlap_batch():
    a = torch.tensor([[0.3], [0.3]])
    return Batch(obs=torch.tensor([[1.0, 0.0], [0.0, 1.0]]), next_obs=torch.zeros(2, 2), action_novice=a.clone(),
                 action_human=a.clone(), action=a.clone(), reward=torch.zeros(2), done=torch.zeros(2),
                 intervene=torch.tensor([1.0, 0.0]), takeover_start=torch.tensor([1.0, 0.0]))


@pytest.mark.parametrize("algo", ["pvp", "pvp-sp"])
def test_continuous_pv_term_on_an_overlapping_takeover_keeps_only_the_human_label(algo):
    v = variant(algo, discrete=False)
    cfg = resolve_learner_config(LearnerConfig(hidden=[]), v)
    cls = TD3Learner if v.base == "td3" else SACLearner
    learner = cls(obs_dim=2, act_dim=1, cfg=cfg, variant=v, seed=0)
    b = _continuous_overlap_batch()
    with torch.no_grad():
        q = learner.critic(b.obs[:1], b.action_human[:1])[:, 0]  # (2,) the twin critics at the intervened row
    expected = ((q - 1) ** 2).sum().item() / 2  # averaged over N = 2 rows, summed over the twin critics
    assert learner.critic_loss(b)[1]["pv"].item() == pytest.approx(expected, rel=1e-5)
