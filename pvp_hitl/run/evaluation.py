"""Evaluation of the novice alone (no human) on a task's test seeds (DESIGN.md, "Runs")."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from pvp_hitl.envs.novice_env import NoHuman, NoviceEnv
from pvp_hitl.tasks import Task

EVAL_KEYS = ("success_rate", "episodic_return", "episodic_cost", "route_completion")


def evaluate(task: Task, policy: Callable[[Any], Any], episodes: int) -> dict[str, float]:
    """Run ``policy`` on the first ``episodes`` test seeds of ``task``; mean success rate,
    episodic task return, episodic cost and final route completion."""
    if episodes <= 0:
        raise ValueError(f"evaluation episodes must be positive, got {episodes}")
    env = NoviceEnv(task, NoHuman(), seeds="test")
    returns, costs, successes, completions = [], [], [], []
    for _ in range(episodes):
        obs, _ = env.reset()
        ret = cost = 0.0
        while True:
            obs, _, terminated, truncated, info = env.step(policy(obs))
            ret += info["reward"]
            cost += info["cost"]
            if terminated or truncated:
                break
        returns.append(ret)
        costs.append(cost)
        successes.append(float(info["success"]))
        completions.append(float(info["route_completion"]))
    return {
        "success_rate": float(np.mean(successes)),
        "episodic_return": float(np.mean(returns)),
        "episodic_cost": float(np.mean(costs)),
        "route_completion": float(np.mean(completions)),
    }
