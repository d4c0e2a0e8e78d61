"""The imitation learners (BC, HG-DAgger, IWR; pvp_hitl/learners/imitation.py): IWR's weights and the losses
against hand-computed values."""

import math

import gymnasium as gym
import numpy as np
import pytest
import torch

from pvp_hitl.config import LearnerConfig
from pvp_hitl.learners.buffers import BalancedSampler, Batch, buffer_factory
from pvp_hitl.learners.imitation import ImitationLearner, iwr_weights
from pvp_hitl.learners.variants import resolve_learner_config, variant


def _two_steps():
    """Two continuous steps (obs dim 2, action dim 1): step 0 the human's, step 1 the novice's."""
    zeros = torch.zeros(2, 2)
    action = torch.tensor([[-0.5], [0.25]])
    return Batch(obs=zeros, next_obs=zeros, action_novice=action, action_human=action, action=action,
                 reward=torch.zeros(2), done=torch.zeros(2), intervene=torch.tensor([1.0, 0.0]),
                 takeover_start=torch.tensor([1.0, 0.0]))


def _sampler_with(intervene, obs_space, act_space):
    sampler = BalancedSampler(buffer_factory(100, obs_space, act_space), balanced=False)
    for i in intervene:
        sampler.add(obs=np.zeros(obs_space.shape), next_obs=np.zeros(obs_space.shape), action_novice=act_space.sample(),
                    action_human=act_space.sample(), action=act_space.sample(), reward=0.0, done=False,
                    intervene=i, takeover_start=i)
    return sampler


def test_iwr_weights_follow_the_novice_human_count_ratio():
    intervene = torch.tensor([1.0, 0.0, 0.0, 1.0])
    assert iwr_weights(intervene, n_novice=6, n_human=2).tolist() == [3.0, 1.0, 1.0, 3.0]
    assert iwr_weights(intervene, n_novice=0, n_human=4).tolist() == [1.0] * 4
    assert iwr_weights(torch.zeros(3), n_novice=3, n_human=0).tolist() == [1.0] * 3


@pytest.mark.parametrize("algo", ["iwr", "hg-dagger"])
def test_discrete_imitation_loss_matches_hand_computation(algo):
    v = variant(algo, discrete=True)
    obs_space, act_space = gym.spaces.Box(0, 10, (7, 7, 3), np.uint8), gym.spaces.Discrete(3)
    learner = ImitationLearner((7, 7, 3), act_space, resolve_learner_config(LearnerConfig(), v), v, seed=0)
    learner.bind(_sampler_with([1, 0, 0, 0, 0, 0, 0, 1], obs_space, act_space))  # 6 novice, 2 human steps
    with torch.no_grad():  # logits = the head's bias, whatever the state
        learner.policy.head.weight.zero_()
        learner.policy.head.bias.copy_(torch.tensor([0.5, -1.0, 2.0]))
    zeros = torch.zeros((4, 7, 7, 3), dtype=torch.uint8)
    action, intervene = torch.tensor([0, 2, 1, 2]), torch.tensor([1.0, 0.0, 0.0, 1.0])
    b = Batch(obs=zeros, next_obs=zeros, action_novice=action, action_human=action, action=action,
              reward=torch.zeros(4), done=torch.zeros(4), intervene=intervene, takeover_start=intervene)
    logits = np.array([0.5, -1.0, 2.0])
    ce = np.log(np.exp(logits).sum()) - logits[action.numpy()]
    w = np.array([3.0, 1.0, 1.0, 3.0]) if algo == "iwr" else np.ones(4)
    assert learner.loss(b)[0].item() == pytest.approx((w * ce).sum() / w.sum(), rel=1e-6)


def test_continuous_iwr_loss_matches_hand_computation():
    v = variant("iwr", discrete=False)
    act_space = gym.spaces.Box(-1, 1, (1,), np.float32)
    learner = ImitationLearner((2,), act_space, resolve_learner_config(LearnerConfig(hidden=[]), v), v, seed=0)
    learner.bind(_sampler_with([1, 0, 0, 0], gym.spaces.Box(-1, 1, (2,), np.float32), act_space))  # ratio 3
    with torch.no_grad():  # μ(s) = tanh(0.3)
        learner.policy.net[0].weight.zero_()
        learner.policy.net[0].bias.fill_(0.3)
    b = _two_steps()
    se = (math.tanh(0.3) - b.action.numpy()[:, 0]) ** 2
    w = np.array([3.0, 1.0])  # step 0 is the human step
    assert learner.loss(b)[0].item() == pytest.approx((w * se).sum() / w.sum(), rel=1e-6)
