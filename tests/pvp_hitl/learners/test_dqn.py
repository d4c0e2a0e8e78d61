"""Fix 2 of issue 15: DQN's TD term carries the ½ of TD3's (PV : TD = 1 : 1, eq:pvp-main-loss), with
Huber and gradient-norm clipping as options; fix 7: the DQN baseline's exploration schedules."""

import pytest
import torch

from pvp_hitl.config import LearnerConfig
from pvp_hitl.learners import losses
from pvp_hitl.learners.buffers import Batch
from pvp_hitl.learners.dqn import DQNLearner
from pvp_hitl.learners.variants import resolve_learner_config, variant


def _dqn(algo="pvp", **overrides):
    v = variant(algo, discrete=True)
    learner = DQNLearner((7, 7, 3), 3, resolve_learner_config(LearnerConfig(**overrides), v), v, seed=0,
                         total_steps=1000)
    with torch.no_grad():
        learner.q.head.weight.zero_()
        learner.q.head.bias.copy_(torch.tensor([3.0, -1.0, 2.0]))
        learner.q_target.load_state_dict(learner.q.state_dict())
        learner.q_target.head.bias.zero_()
    return learner


def _batch():
    zeros = torch.zeros((1, 7, 7, 3), dtype=torch.uint8)
    return Batch(obs=zeros, next_obs=zeros, action_novice=torch.tensor([1]), action_human=torch.tensor([0]),
                 action=torch.tensor([0]), reward=torch.zeros(1), done=torch.zeros(1), intervene=torch.zeros(1),
                 takeover_start=torch.zeros(1))


def test_dqn_td_term_is_half_the_squared_error_as_td3s():
    assert _dqn().loss(_batch())[1]["td"].item() == pytest.approx(0.5 * 3.0 ** 2)


def test_dqn_huber_td_term_is_linear_beyond_one():
    assert _dqn(td_loss="huber").loss(_batch())[1]["td"].item() == pytest.approx(0.5 * (3.0 - 0.5))


def test_td_loss_rejects_an_unknown_kind():
    with pytest.raises(ValueError, match="unknown TD loss"):
        losses.td_loss(torch.zeros(2), torch.zeros(2), kind="l1")
    with pytest.raises(ValueError, match="td_loss must be one of"):
        resolve_learner_config(LearnerConfig(td_loss="l1"), variant("pvp", discrete=True))


def test_gradient_norm_clipping_bounds_the_step():
    free, clipped = _dqn(), _dqn(max_grad_norm=1e-3)
    before = clipped.opt.params.clone()
    free.update(_batch())
    clipped.update(_batch())
    # Adam normalises the step, so compare the gradients the optimiser saw
    assert free.opt.grad.norm().item() > 1.0
    assert clipped.opt.grad.norm().item() == pytest.approx(1e-3, rel=1e-3)
    assert not torch.equal(before, clipped.opt.params)


@pytest.mark.parametrize(("schedule", "at_start", "at_10pct", "at_30pct"),
                         [("standard", 1.0, 0.05, 0.05), ("appendix", 0.0, 0.05 / 3, 0.05)])
def test_dqn_exploration_schedules(schedule, at_start, at_10pct, at_30pct):
    learner = _dqn("dqn", exploration_schedule=schedule)
    assert [learner.epsilon(s) for s in (0, 100, 300)] == pytest.approx([at_start, at_10pct, at_30pct])


def test_dqn_baseline_follows_the_appendix_schedule_by_default():
    # the stronger of the two schedules on minigrid-tworoom over 3 seeds (bench/README.md)
    assert _dqn("dqn").epsilon(0) == 0.0 and _dqn("dqn").epsilon(300) == pytest.approx(0.05)
