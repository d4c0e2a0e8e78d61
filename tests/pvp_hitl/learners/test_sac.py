"""The SAC learner and its variants. HACO (fix 3 of issue 15) as Li et al. (2022) define it: the cost
1 − cos(a_h, a_n) charged only at a takeover start, Q^C learned on the novice action, twin cost critics (min
over them in the target and in the actor); ``haco-pvp-repo`` keeps the PVP repository's rewrite. SAC-Lag
(fix 8, Table 1's row): a learned Lagrange multiplier on a safety-cost critic."""

import math

import numpy as np
import pytest
import torch

from pvp_hitl.config import LearnerConfig
from pvp_hitl.learners.buffers import Batch
from pvp_hitl.learners.losses import intervention_cost
from pvp_hitl.learners.sac import SACLearner
from pvp_hitl.learners.variants import resolve_learner_config, variant

GAMMA = 0.9
COST_W = ([[[0.5], [1.0], [1.0]], [[-1.0], [0.5], [2.0]]], [[[0.25]], [[1.0]]])  # two linear cost critics


def _qc(s, a):
    w, b = np.array(COST_W[0])[:, :, 0], np.array(COST_W[1])[:, 0, 0]
    return w @ np.array([s[0], s[1], a]) + b


def _haco():
    v = variant("haco", discrete=False)
    learner = SACLearner(obs_dim=2, act_dim=1, cfg=resolve_learner_config(LearnerConfig(hidden=[], gamma=GAMMA), v),
                         variant=v, seed=0)
    with torch.no_grad():
        learner.cost_critic.layers[0].weight.copy_(torch.tensor(COST_W[0]))
        learner.cost_critic.layers[0].bias.copy_(torch.tensor(COST_W[1]))
        learner.cost_critic_target.load_state_dict(learner.cost_critic.state_dict())
        learner.actor.mean.weight.zero_()
        learner.actor.mean.bias.zero_()
        learner.actor.log_std.weight.zero_()
        learner.actor.log_std.bias.fill_(math.log(0.5))
    return learner


def _batch():
    """Three steps: a takeover start, the takeover's second step, a free step."""
    return Batch(obs=torch.tensor([[1.0, 0.0], [0.0, 1.0], [0.5, 0.5]]), next_obs=torch.zeros(3, 2),
                 action_novice=torch.tensor([[0.5], [-0.5], [0.2]]), action_human=torch.tensor([[-0.5], [0.25], [0.1]]),
                 action=torch.tensor([[-0.5], [0.25], [0.2]]), reward=torch.zeros(3), done=torch.ones(3),
                 intervene=torch.tensor([1.0, 1.0, 0.0]), takeover_start=torch.tensor([1.0, 0.0, 0.0]))


def test_cosine_start_cost_is_charged_once_per_takeover():
    b = _batch()
    cost = intervention_cost(b.intervene, b.takeover_start, b.action_human, b.action_novice, "cosine-start")
    assert cost.tolist() == pytest.approx([2.0, 0.0, 0.0])  # cos(−0.5, 0.5) = −1 at the start; 0 after


def test_haco_has_twin_cost_critics_learned_on_the_novice_action():
    learner, b = _haco(), _batch()
    assert learner.cost_critic.n == 2
    _, terms = learner.critic_loss(b)
    s, an = b.obs.numpy(), b.action_novice.numpy()[:, 0]
    y = [2.0, 0.0, 0.0]  # done = 1: no bootstrap; the cosine cost at the takeover start only
    expected = sum(0.5 * np.mean([(_qc(s[i], an[i])[k] - y[i]) ** 2 for i in range(3)]) for k in range(2))
    assert terms["cost"].item() == pytest.approx(expected, rel=1e-5)


def test_haco_actor_adds_the_min_of_the_twin_cost_critics():
    learner, b = _haco(), _batch()
    g = torch.Generator()
    g.set_state(learner.generator.get_state())
    xi = torch.randn((3, 1), generator=g)
    a = torch.tanh(0.5 * xi)
    obs = b.obs
    _, log_prob = learner.actor.sample(obs, xi)
    with torch.no_grad():
        expected = (learner.alpha * log_prob - learner.critic(obs, a).min(dim=0).values
                    + learner.cost_critic(obs, a).min(dim=0).values).mean()
    loss, _, _ = learner.actor_loss(b)
    assert loss.item() == pytest.approx(expected.item(), rel=1e-5)


def test_haco_pvp_repo_keeps_the_rewrite_unit_cost_one_critic_behaviour_action():
    v = variant("haco-pvp-repo", discrete=False)
    cfg = resolve_learner_config(LearnerConfig(hidden=[]), v)
    assert (v.cost_action, v.cost_critics, cfg.haco_cost) == ("behavior", 1, "unit")
    assert SACLearner(2, 1, cfg, v, seed=0).cost_critic.n == 1


# -- SAC-Lag -------------------------------------------------------------------------------------------
def _sac_lag(limit):
    v = variant("sac-lag", discrete=False)
    cfg = resolve_learner_config(LearnerConfig(hidden=[8], cost_limit=limit, lagrange_lr=0.1), v)
    return SACLearner(obs_dim=2, act_dim=1, cfg=cfg, variant=v, seed=0)


def _cost_batch(cost):
    return Batch(obs=torch.ones(4, 2), next_obs=torch.ones(4, 2), action_novice=torch.zeros(4, 1),
                 action_human=torch.zeros(4, 1), action=torch.zeros(4, 1), reward=torch.zeros(4), done=torch.zeros(4),
                 intervene=torch.zeros(4), takeover_start=torch.zeros(4), cost=torch.full((4,), cost))


def test_sac_lag_learns_its_multiplier_from_the_cost_critic():
    over, under = _sac_lag(limit=-10.0), _sac_lag(limit=10.0)  # Q^C ≈ 0 at the start
    for _ in range(3):
        over.update(_cost_batch(1.0))
        under.update(_cost_batch(1.0))
    assert over.lagrange.item() > 1.0 > under.lagrange.item()
    assert "log_lagrange" in over.state_dict() and "log_lagrange" in over.weights()
