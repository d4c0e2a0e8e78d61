"""Doubles shared by the tests of pvp_hitl: the small minigrid-empty config that most end-to-end tests train."""

from typing import Any

from pvp_hitl.config import RunConfig


def small(steps: int = 200, **overrides: Any) -> RunConfig:
    """PVP on minigrid-empty, seed 0, ``steps`` steps (learning from step 50, two gradient steps a step), evaluated
    only at the end on 3 episodes, no progress bar; ``overrides`` replace whole top-level tables or keys."""
    data = {"task": "minigrid-empty", "algo": "pvp", "steps": steps, "seed": 0,
            "learner": {"batch_size": 32, "learning_starts": 50, "gradient_steps": 2, "buffer_size": 5000},
            "eval": {"every": 0, "episodes": 3}, "run": {"checkpoint_every": 10_000, "progress": False}}
    data.update(overrides)
    return RunConfig.from_dict(data)
