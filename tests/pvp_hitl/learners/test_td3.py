"""Fix 5 of issue 15: TD3 loss tests that tell the target networks from the online ones (different
weights), the target-noise clamp, the policy delay, polyak averaging and an intervened step whose
human action equals the novice's."""

import copy

import numpy as np
import pytest
import torch

from pvp_hitl.config import LearnerConfig
from pvp_hitl.learners.buffers import Batch
from pvp_hitl.learners.td3 import TD3Learner
from pvp_hitl.learners.variants import resolve_learner_config, variant

GAMMA = 0.9
ONLINE = ([[[1.0], [0.0], [2.0]], [[0.0], [1.0], [-1.0]]], [[[0.5]], [[0.0]]])  # Q1 = s0 + 2a + .5, Q2 = s1 - a
TARGET = ([[[-1.0], [3.0], [1.0]], [[2.0], [0.5], [4.0]]], [[[1.0]], [[-2.0]]])  # Q̂1 = -s0 + 3s1 + a + 1, ...


def _td3(algo="pvp-reward", **overrides):
    v = variant(algo, discrete=False)
    cfg = resolve_learner_config(LearnerConfig(hidden=[], gamma=GAMMA, stop_td_at_takeover_start=False,
                                               **{"target_policy_noise": 0.0, **overrides}), v)
    learner = TD3Learner(obs_dim=2, act_dim=1, cfg=cfg, variant=v, seed=0)
    with torch.no_grad():
        for critic, (w, b) in ((learner.critic, ONLINE), (learner.critic_target, TARGET)):
            critic.layers[0].weight.copy_(torch.tensor(w))
            critic.layers[0].bias.copy_(torch.tensor(b))
        learner.actor.net[0].weight.copy_(torch.tensor([[1.0, -1.0]]))  # μ(s) = tanh(s0 - s1)
        learner.actor.net[0].bias.zero_()
        learner.actor_target.net[0].weight.zero_()
        learner.actor_target.net[0].bias.fill_(0.25)  # μ̂(s') = tanh(0.25), unlike μ
    return learner


def _q(w_b, s, a):
    w, b = np.array(w_b[0])[:, :, 0], np.array(w_b[1])[:, 0, 0]
    return w @ np.array([s[0], s[1], a]) + b


def _batch(a_h=(-0.5,), a_n=(0.5,)):
    a_h, a_n = torch.tensor([list(a_h), [0.25]]), torch.tensor([list(a_n), [-0.5]])
    return Batch(obs=torch.tensor([[1.0, 0.0], [0.0, 1.0]]), next_obs=torch.tensor([[0.5, -1.0], [1.0, 1.0]]),
                 action_novice=a_n, action_human=a_h, action=torch.stack([a_h[0], a_n[1]]),
                 reward=torch.tensor([3.0, 5.0]), done=torch.tensor([0.0, 0.0]),
                 intervene=torch.tensor([1.0, 0.0]), takeover_start=torch.tensor([1.0, 0.0]))


def _td(learner, b, next_action):
    s, s2, a, r = b.obs.numpy(), b.next_obs.numpy(), b.action.numpy()[:, 0], b.reward.numpy()
    y = [r[i] + GAMMA * _q(TARGET, s2[i], next_action[i]).min() for i in range(2)]
    return sum(0.5 * np.mean([(_q(ONLINE, s[i], a[i])[k] - y[i]) ** 2 for i in range(2)]) for k in range(2))


def test_td3_target_uses_the_target_actor_and_the_target_critics():
    learner, b = _td3(), _batch()
    expected = _td(learner, b, [np.tanh(0.25)] * 2)
    assert learner.critic_loss(b)[1]["td"].item() == pytest.approx(expected, rel=1e-6)


def test_td3_target_policy_noise_is_clamped_to_the_clip():
    learner, b = _td3(target_policy_noise=100.0, target_noise_clip=0.5), _batch()
    noise = torch.randn((2, 1), generator=copy.deepcopy(learner.generator)) * 100.0  # the draw critic_loss makes
    next_action = np.clip(np.tanh(0.25) + noise.clamp(-0.5, 0.5).numpy()[:, 0], -1, 1)
    assert set(np.abs(noise.numpy()[:, 0]) > 0.5) == {True}  # the clip is active on both rows
    assert learner.critic_loss(b)[1]["td"].item() == pytest.approx(_td(learner, b, next_action), rel=1e-6)


def test_td3_actor_and_targets_move_only_every_policy_delay_updates_by_polyak():
    learner, b = _td3(policy_delay=2, tau=0.1), _batch()
    actor0, actor_t0 = copy.deepcopy(learner.actor.state_dict()), copy.deepcopy(learner.actor_target.state_dict())
    critic_t0 = copy.deepcopy(learner.critic_target.state_dict())
    terms = learner.update(b)
    assert "actor" not in terms
    for now, before in ((learner.actor, actor0), (learner.actor_target, actor_t0), (learner.critic_target, critic_t0)):
        assert all(torch.equal(now.state_dict()[k], before[k]) for k in before)
    terms = learner.update(b)
    assert "actor" in terms
    assert not torch.equal(learner.actor.state_dict()["net.0.weight"], actor0["net.0.weight"])
    for online, target, before in ((learner.critic, learner.critic_target, critic_t0),
                                   (learner.actor, learner.actor_target, actor_t0)):
        for k, old in before.items():  # θ̂ ← (1 − τ) θ̂ + τ θ, once
            assert torch.allclose(target.state_dict()[k], 0.9 * old + 0.1 * online.state_dict()[k], atol=1e-7)


def test_td3_intervened_step_with_equal_actions_labels_only_the_human_action():
    learner = _td3("pvp")
    b = _batch(a_h=(0.5,), a_n=(0.5,))  # row 0 intervened with a_h = a_n = a
    pv = sum(((_q(ONLINE, b.obs.numpy()[0], 0.5)[k] - 1) ** 2) / 2 for k in range(2))
    assert learner.critic_loss(b)[1]["pv"].item() == pytest.approx(pv, rel=1e-6)
