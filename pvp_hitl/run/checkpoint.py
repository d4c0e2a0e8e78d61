"""Checkpoints: torch files written atomically and loaded with ``weights_only=True``.

A checkpoint goes to a temporary file in the same directory and is moved over the old one
(:mod:`runlog.atomic`): a crash leaves either the old checkpoint or the new one, never a torn
file. Loading never unpickles code: random-generator states travel as JSON strings.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import torch

from human_models import Human
from pvp_hitl.envs.novice_env import NoviceEnv
from pvp_hitl.learners.base import Learner
from pvp_hitl.learners.buffers import BalancedSampler
from runlog.atomic import replace_atomically, write_json


def save_checkpoint(path: str | Path, state: dict[str, Any]) -> None:
    """Write ``state`` (tensors, numbers, strings, nested dicts/lists) atomically."""
    replace_atomically(path, lambda f: torch.save(state, f))


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """Read a checkpoint safely; raises ValueError naming the file if it cannot be read."""
    path = Path(path)
    if not path.exists():
        raise ValueError(f"no checkpoint at {path}")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # torch raises several types for a corrupt or unsafe file
        raise ValueError(f"cannot read checkpoint {path}: {err}") from err


def rng_state(rng: np.random.Generator) -> str:
    """A numpy generator's state as JSON (a checkpoint holds no pickled objects)."""
    return json.dumps(rng.bit_generator.state)


def set_rng_state(rng: np.random.Generator, state: str) -> None:
    rng.bit_generator.state = json.loads(state)


def run_state(*, config: dict[str, Any], counters: dict[str, Any], evals: list[dict[str, float]], env: NoviceEnv,
              human: Human, learner: Learner, sampler: BalancedSampler) -> dict[str, Any]:
    """Everything a run needs to continue exactly from an episode boundary."""
    env_state = env.get_state()
    rngs = {"env": json.dumps(env_state["rng"]), "learner": rng_state(learner.rng)}
    human_rng = human.get_rng_state()
    if human_rng is not None:  # a person at a device has no random state
        rngs["human"] = json.dumps(human_rng)
    return {"config": json.dumps(config), "counters": json.dumps(counters), "evals": json.dumps(evals),
            "rngs": rngs, "env_next_index": env_state["next_index"], "env_episode": env_state["episode"],
            "learner": learner.state_dict(), "buffers": sampler.state_dict()}


def restore_run_state(state: dict[str, Any], *, where: Path, config: dict[str, Any], counters: dict[str, Any],
                      evals: list[dict[str, float]], env: NoviceEnv, human: Human, learner: Learner,
                      sampler: BalancedSampler) -> None:
    """Load :func:`run_state` into the parts of a run (``counters`` and ``evals`` in place)."""
    if json.loads(state["config"]) != config:
        raise ValueError(f"checkpoint in {where} was written by a different configuration")
    try:
        learner.load_state_dict(state["learner"])
        sampler.load_state_dict(state["buffers"])
    except (KeyError, RuntimeError) as err:
        raise ValueError(f"checkpoint in {where} does not match the learner: {err}") from err
    counters.update(json.loads(state["counters"]))
    evals[:] = json.loads(state["evals"])
    env.set_state({"rng": json.loads(state["rngs"]["env"]), "next_index": state["env_next_index"],
                   "episode": state["env_episode"]})
    set_rng_state(learner.rng, state["rngs"]["learner"])
    if "human" in state["rngs"]:
        human.set_rng_state(json.loads(state["rngs"]["human"]))


__all__ = ["load_checkpoint", "restore_run_state", "run_state", "save_checkpoint", "write_json"]
