"""Evaluation (pvp_hitl/run/evaluation.py): the novice alone, the episodes of a human-free shared-control env."""

from __future__ import annotations

import numpy as np
import pytest

from human_models import NoHuman
from pvp_hitl.envs.novice_env import NoviceEnv
from pvp_hitl.run.evaluation import evaluate, split_seeds
from pvp_hitl.tasks import make_task


def _policy(obs) -> int:
    """A deterministic policy that does not always do the same thing: 0, 1 or 2 from the observation."""
    return int(np.asarray(obs, dtype=np.int64).sum()) % 3


def _novice_env_scores(task, policy, episodes: int, split: str) -> dict[str, float]:
    """The scores of the same episodes played through ``NoviceEnv`` with ``NoHuman`` (the former evaluation)."""
    env = NoviceEnv(task, NoHuman(), seeds="test")
    seeds = split_seeds(task, split)
    rows = []
    for k in range(episodes):
        obs, _ = env.reset(options={"task_seed": int(seeds[k])})
        ret = cost = 0.0
        while True:
            obs, _, terminated, truncated, info = env.step(policy(obs))
            ret, cost = ret + info["reward"], cost + info["cost"]
            if terminated or truncated:
                break
        rows.append((float(info["success"]), ret, cost, float(info["route_completion"])))
    success, ret, cost, completion = (float(np.mean(c)) for c in zip(*rows, strict=True))
    return {"success_rate": success, "episodic_return": ret, "episodic_cost": cost, "route_completion": completion}


def test_evaluation_asks_the_oracle_for_no_label():
    task = make_task("minigrid-empty")

    def forbidden(*args):
        raise AssertionError("an evaluation step asked the oracle for C(s, a)")

    task.oracle = forbidden  # shared control labels every step with it; nobody in an evaluation reads the labels
    scores = evaluate(task, _policy, 3, "val")
    assert set(scores) == {"success_rate", "episodic_return", "episodic_cost", "route_completion"}


@pytest.mark.parametrize("split", ["val", "test"])
def test_evaluation_scores_equal_those_of_a_novice_env_without_a_human(split):
    task = make_task("minigrid-tworoom")
    assert evaluate(task, _policy, 4, split) == _novice_env_scores(task, _policy, 4, split)
