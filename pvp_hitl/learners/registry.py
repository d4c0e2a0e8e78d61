"""The learner of an algorithm: :func:`build_learner` (docs/design.md, "The learners")."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from pvp_hitl.config import RunConfig
from pvp_hitl.learners.base import Learner
from pvp_hitl.learners.dqn import DQNLearner
from pvp_hitl.learners.imitation import ImitationLearner
from pvp_hitl.learners.sac import SACLearner
from pvp_hitl.learners.td3 import TD3Learner
from pvp_hitl.learners.variants import Variant


def build_learner(cfg: RunConfig, v: Variant, observation_space: gym.Space, action_space: gym.Space) -> Learner:
    """The learner of the variant ``v`` for the spaces, with the resolved hyper-parameters of ``cfg``
    (see :func:`pvp_hitl.learners.variants.resolve_run_config`)."""
    lcfg = cfg.learner
    if v.base == "dqn":
        return DQNLearner(observation_space.shape, action_space.n, lcfg, v, cfg.seed, cfg.steps)
    if v.base == "imitation":
        return ImitationLearner(observation_space.shape, action_space, lcfg, v, cfg.seed, cfg.steps)
    obs_dim, act_dim = int(np.prod(observation_space.shape)), int(np.prod(action_space.shape))
    if v.base == "sac":
        return SACLearner(obs_dim, act_dim, lcfg, v, cfg.seed)
    if v.base == "td3":
        return TD3Learner(obs_dim, act_dim, lcfg, v, cfg.seed)
    raise ValueError(f"variant base {v.base!r} has no learner; resolve it with pvp_hitl.learners.variants.variant")
