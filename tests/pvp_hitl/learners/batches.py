"""The hand-made continuous batch and linear critics that the loss tests of TD3 (test_losses.py) and of the
SAC-based baselines (test_baselines.py) compute their expected values on."""

import numpy as np
import torch

from pvp_hitl.learners.buffers import Batch


def continuous_batch() -> Batch:
    """Two continuous steps (obs dim 2, action dim 1): step 0 taken over (a = a_h), step 1 not (a = a_n)."""
    return Batch(
        obs=torch.tensor([[1.0, 0.0], [0.0, 1.0]]),
        next_obs=torch.tensor([[0.0, 0.0], [1.0, 1.0]]),
        action_novice=torch.tensor([[0.5], [-0.5]]),
        action_human=torch.tensor([[-0.5], [0.25]]),
        action=torch.tensor([[-0.5], [-0.5]]),
        reward=torch.tensor([3.0, 5.0]),
        done=torch.tensor([0.0, 1.0]),
        intervene=torch.tensor([1.0, 0.0]),
        takeover_start=torch.tensor([1.0, 0.0]),
    )


def linear_q(s, a) -> np.ndarray:
    """The two linear critics the tests set, by hand: Q1 = s0 + 2a + 0.5, Q2 = s1 - a."""
    return np.array([s[0] + 2 * a + 0.5, s[1] - a])
