"""human_models/actions.py: the simulated human's proposal (ε action, intended action and its noise, no brake)
and the density takeover test, with a hand-made expert and oracle."""

import math

import numpy as np
import pytest

from human_models.actions import ActionModel, density_below, expert_gaussian, log_density
from human_models.params import HumanParams

BOUNDS = (np.array([-1.0, -1.0]), np.array([1.0, 1.0]))  # [steering, throttle]


class Expert:
    def __call__(self, state):
        return np.array([0.5, -0.4], dtype=np.float32)  # steers right, brakes


class GaussianExpert(Expert):
    def distribution(self, state):
        return np.array([0.0, 0.0]), np.array([0.5, 2.0])


class Oracle:
    def violating_action(self, state, rng):
        return np.array([-1.0, -1.0], dtype=np.float32)


def _model(expert=None, **params):
    return ActionModel(expert or Expert(), Oracle(), HumanParams(**params), bounds=BOUNDS, throttle_axis=1)


def test_with_epsilon_one_the_proposal_is_the_oracles_violating_action():
    assert _model()(None, np.random.default_rng(0), 1.0).tolist() == [-1.0, -1.0]
    assert _model()(None, np.random.default_rng(0), 0.0).tolist() == pytest.approx([0.5, -0.4])


def test_no_brake_clips_the_throttle_at_zero_for_every_proposal_the_epsilon_one_included():
    m = _model(no_brake=True)
    assert m(None, np.random.default_rng(0), 0.0).tolist() == pytest.approx([0.5, 0.0])
    assert m(None, np.random.default_rng(0), 1.0).tolist() == [-1.0, 0.0]


def test_gaussian_noise_has_sigma_per_axis_around_the_expert_and_stays_in_the_bounds():
    m, rng = _model(action_noise="gaussian", action_sigma=0.1), np.random.default_rng(1)
    a = np.array([m(None, rng, 0.0) for _ in range(4000)])
    assert a.mean(axis=0) == pytest.approx([0.5, -0.4], abs=0.01)
    assert a.std(axis=0) == pytest.approx([0.1, 0.1], rel=0.05)
    wide = _model(action_noise="gaussian", action_sigma=5.0)
    b = np.array([wide(None, rng, 0.0) for _ in range(200)])
    assert b.min() >= -1.0 and b.max() <= 1.0 and (np.abs(b) == 1.0).any()


def test_teacher_noise_draws_from_a_stochastic_experts_own_gaussian():
    m, rng = _model(GaussianExpert(), action_noise="teacher"), np.random.default_rng(2)
    a = np.array([m(None, rng, 0.0) for _ in range(4000)])
    assert a[:, 0].std() == pytest.approx(0.5, rel=0.05)  # the throttle's std 2 is clipped to [-1, 1]


def test_a_deterministic_expert_needs_a_declared_std_and_noise_needs_the_bounds():
    with pytest.raises(ValueError, match="action_sigma must be > 0 for action_noise 'teacher'"):
        _model(action_noise="teacher")
    with pytest.raises(ValueError, match="needs the task's \\(continuous\\) action bounds"):
        ActionModel(Expert(), Oracle(), HumanParams(action_noise="gaussian", action_sigma=0.1))


def test_expert_gaussian_is_the_experts_own_or_its_action_with_the_declared_std():
    mean, std = expert_gaussian(Expert(), None, 0.3)
    assert mean.tolist() == pytest.approx([0.5, -0.4]) and std.tolist() == [0.3, 0.3]
    assert expert_gaussian(GaussianExpert(), None, 0.3)[1].tolist() == [0.5, 2.0]


def test_log_density_is_the_diagonal_gaussians_and_density_below_compares_it_with_the_threshold():
    mean, std = np.array([0.0, 1.0]), np.array([0.5, 2.0])
    expected = sum(-0.5 * ((x - m) / s) ** 2 - math.log(s * math.sqrt(2 * math.pi))
                   for x, m, s in zip([0.2, -1.0], mean, std, strict=True))
    assert log_density([0.2, -1.0], mean, std) == pytest.approx(expected)
    at_mean = math.exp(log_density([0.0, 0.0], *expert_gaussian(GaussianExpert(), None, 0.0)))
    assert not density_below(GaussianExpert(), None, [0.0, 0.0], 0.0, at_mean * 0.99)
    assert density_below(GaussianExpert(), None, [0.0, 0.0], 0.0, at_mean * 1.01)
