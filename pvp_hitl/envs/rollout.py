"""Roll out a fixed (non-learning) novice with a simulated human and return its step log.

For studying the human model and the bound without training: ``rollout_log`` returns a
``steps.csv``-shaped DataFrame (see :mod:`runlog.steplog`).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from typing import Any

import gymnasium as gym
import numpy as np
import pandas as pd

from pvp_hitl.envs.novice_env import make_novice_env
from runlog.progress import progress as progress_display
from runlog.steplog import columns, record_to_row

NovicePolicy = Callable[[Any, np.random.Generator], Any]
NOVICES = ("random", "biased", "expert")


def novice_policy(novice: str | NovicePolicy, space: gym.Space, env: Any) -> NovicePolicy:
    """A fixed novice: one of :data:`NOVICES` or a callable ``(obs, rng) -> action`` (returned as is)."""
    if callable(novice):
        return novice
    if novice == "random":
        if isinstance(space, gym.spaces.Discrete):
            return lambda obs, rng: int(rng.integers(space.n))
        return lambda obs, rng: rng.uniform(space.low, space.high).astype(np.float32)
    if novice == "biased":
        # Prefers one action (forward for MiniGrid; steer right and brake for continuous tasks),
        # otherwise random: a novice with systematic errors.
        if isinstance(space, gym.spaces.Discrete):
            return lambda obs, rng: 2 if rng.random() < 0.6 else int(rng.integers(space.n))
        return lambda obs, rng: (
            np.clip(np.array([0.5, -0.5], dtype=np.float32)[: space.shape[0]] + rng.normal(0, 0.2, space.shape), -1, 1)
            .astype(np.float32)
        )
    if novice == "expert":
        return lambda obs, rng: env.task.expert(env.state)
    raise ValueError(f"unknown novice {novice!r}; use 'random', 'biased', 'expert' or a callable")


def with_horizon(human: Mapping[str, Any] | Any, steps: int) -> Mapping[str, Any] | Any:
    """A simulated human's parameters with the rollout's ``steps`` as its horizon (a fatigued human's ramp
    spans the rollout); any other human specification as given."""
    if isinstance(human, Mapping) and human.get("kind", "simulated") == "simulated" and "horizon" not in human:
        return {**human, "horizon": steps}
    return human


def rollout_log(
    task_id: str,
    *,
    human: Mapping[str, Any] | Any,
    novice: str | NovicePolicy = "random",
    steps: int,
    seed: int,
) -> pd.DataFrame:
    """Run ``steps`` shared-control steps of a fixed novice and return the per-step log.

    Args:
        task_id: the task.
        human: SimulatedHuman parameters (a mapping) or any human specification of
            :func:`pvp_hitl.make_novice_env`.
        novice: "random", "biased", "expert" or a callable ``(obs, rng) -> action``.
        steps: number of environment steps (episodes are cut where the budget ends).
        seed: seeds the layouts, the human and the novice.
    """
    if steps <= 0:
        raise ValueError(f"steps must be positive, got {steps}")
    env = make_novice_env(task_id, with_horizon(human, steps), seed=seed)
    space = env.action_space
    action_dim = None if isinstance(space, gym.spaces.Discrete) else int(np.prod(space.shape))
    policy = novice_policy(novice, space, env)
    rng = np.random.default_rng(seed + 1)
    rows = []
    obs, _ = env.reset(seed=seed)
    episode = 0
    for step in range(steps):
        obs, _, terminated, truncated, record = env.step(policy(obs, rng))
        rows.append(record_to_row(record, step=step, episode=episode, action_dim=action_dim))
        if terminated or truncated:
            episode += 1
            obs, _ = env.reset()
    env.close()
    return pd.DataFrame(rows, columns=columns(action_dim))


def rollout_totals(task_id: str, *, human: Mapping[str, Any] | Any, novice: str | NovicePolicy = "random",
                   steps: int, seed: int, progress: bool = False) -> dict[str, float]:
    """Run ``steps`` steps of a fixed novice and return totals: steps, episodes, successes, human
    steps, behaviour violations, cost, the intervention and success rates, and steps per second."""
    if steps <= 0:
        raise ValueError(f"steps must be positive, got {steps}")
    env = make_novice_env(task_id, with_horizon(human, steps), seed=seed)
    policy = novice_policy(novice, env.action_space, env)
    rng = np.random.default_rng(seed + 1)
    obs, _ = env.reset(seed=seed)
    totals = {"steps": 0, "episodes": 0, "successes": 0, "human_steps": 0, "violations": 0, "cost": 0.0}
    start = time.perf_counter()
    with progress_display(steps, unit="step", desc="rollout", enabled=progress) as bar:
        for _ in range(steps):
            obs, _, terminated, truncated, info = env.step(policy(obs, rng))
            totals["steps"] += 1
            totals["human_steps"] += info["intervene"]
            totals["violations"] += info["violation_behavior"]
            totals["cost"] += info["cost"]
            if terminated or truncated:
                totals["episodes"] += 1
                totals["successes"] += info["success"]
                obs, _ = env.reset()
            bar.update(1)
            if totals["steps"] % 200 == 0:
                bar.set_postfix(takeover=f"{totals['human_steps'] / totals['steps']:.2f}")
    env.close()
    totals["intervention_rate"] = totals["human_steps"] / totals["steps"]
    totals["success_rate"] = totals["successes"] / max(totals["episodes"], 1)
    totals["steps_per_second"] = totals["steps"] / (time.perf_counter() - start)
    return totals
