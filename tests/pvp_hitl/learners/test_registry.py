"""pvp_hitl/learners/registry.py: each algorithm's variant gets the learner of its base, built for the spaces."""

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

from pvp_hitl.config import RunConfig
from pvp_hitl.learners.dqn import DQNLearner
from pvp_hitl.learners.imitation import ImitationLearner
from pvp_hitl.learners.registry import build_learner
from pvp_hitl.learners.sac import SACLearner
from pvp_hitl.learners.td3 import TD3Learner
from pvp_hitl.learners.variants import resolve_run_config, variant

GRID, TURN = gym.spaces.Box(0, 10, (7, 7, 3), np.uint8), gym.spaces.Discrete(3)
ROAD, DRIVE = gym.spaces.Box(-1, 1, (5,), np.float32), gym.spaces.Box(-1, 1, (2,), np.float32)


@pytest.mark.parametrize(("algo", "discrete", "cls"), [
    ("pvp", True, DQNLearner), ("dqn", True, DQNLearner), ("bc", True, ImitationLearner),
    ("pvp", False, TD3Learner), ("td3", False, TD3Learner), ("haco", False, SACLearner),
    ("iwr", False, ImitationLearner),
])
def test_each_variant_gets_the_learner_of_its_base(algo, discrete, cls):
    v = variant(algo, discrete=discrete)
    cfg = resolve_run_config(RunConfig.from_dict({"task": "minigrid-empty" if discrete else "highway", "algo": algo,
                                                  "steps": 100, "seed": 0, "learner": {"hidden": [8]}}), v)
    learner = build_learner(cfg, v, GRID if discrete else ROAD, TURN if discrete else DRIVE)
    assert type(learner) is cls


def test_a_variant_whose_base_has_no_learner_is_a_named_error():
    other = dataclasses.replace(variant("td3", discrete=False), base="ppo")
    cfg = RunConfig.from_dict({"task": "highway", "algo": "td3", "steps": 100, "seed": 0})
    with pytest.raises(ValueError, match="variant base 'ppo' has no learner"):
        build_learner(cfg, other, ROAD, DRIVE)
