"""Doubles of the run tests: a task whose reward is noise, and a tiny finished run to load, evaluate or verify."""

from pathlib import Path

import numpy as np

from pvp_hitl.config import RunConfig
from pvp_hitl.run.trainer import train


def noisy_reward(task_class: type) -> type:
    """``task_class`` with its task reward replaced by noise: a reward-free learner learns the same weights."""

    class NoisyReward(task_class):
        def _step(self, action):
            obs, _, terminated, truncated, info = super()._step(action)
            return obs, float(np.random.default_rng().normal()), terminated, truncated, info

    NoisyReward.__name__ = NoisyReward.__qualname__ = f"NoisyReward{task_class.__name__}"
    return NoisyReward


def tiny_run(path: Path, *, steps: int, batch_size: int, buffer_size: int, every: int, episodes: int,
             **run: object) -> Path:
    """Train PVP on minigrid-empty (seed 0, one gradient step per step from step 20) into ``path``; ``every`` and
    ``episodes`` are the evaluations', ``run`` more keys of the ``[run]`` table."""
    train(RunConfig.from_dict({
        "task": "minigrid-empty", "algo": "pvp", "steps": steps, "seed": 0,
        "learner": {"batch_size": batch_size, "learning_starts": 20, "gradient_steps": 1, "buffer_size": buffer_size},
        "eval": {"every": every, "episodes": episodes}, "run": {"progress": False, **run}}), path)
    return path
