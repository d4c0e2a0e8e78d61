"""Checkpoints: torch files written atomically and loaded with ``weights_only=True``.

A checkpoint goes to a temporary file in the same directory and is moved over the old one
(:mod:`runlog.atomic`): a crash leaves either the old checkpoint or the new one, never a torn
file. Loading never unpickles code: random-generator states travel as JSON strings.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np
import torch

from human_models import Human
from pvp_hitl.envs.novice_env import NoviceEnv
from pvp_hitl.learners.base import Learner
from pvp_hitl.learners.buffers import BalancedSampler
from pvp_hitl.run.weights import torch_error
from runlog.atomic import write_bytes, write_json

MAGIC = b"PVPHITL-CKPT1\n"  # then 32 bytes of SHA-256 of the payload, then the torch file
PREVIOUS = ".prev"  # checkpoint.pt -> checkpoint.prev.pt: the last two are kept


class CheckpointError(ValueError):
    """A checkpoint that is missing, unreadable, corrupt (its digest does not match) or not a run state."""


def previous_path(path: str | Path) -> Path:
    """Where the checkpoint before ``path`` is kept (``checkpoint.prev.pt``)."""
    path = Path(path)
    return path.with_name(path.stem + PREVIOUS + path.suffix)


def pending_path(path: str | Path) -> Path:
    """Where :func:`save_checkpoint` writes the new checkpoint before moving it to ``path``."""
    path = Path(path)
    return path.with_name(f".{path.name}.new")


def complete_interrupted_save(path: str | Path) -> None:
    """Finish a :func:`save_checkpoint` that a kill cut after its new file was written (that file is whole:
    it was itself written atomically, and its digest is checked on load)."""
    path = Path(path)
    if pending_path(path).exists():
        if path.exists():
            os.replace(path, previous_path(path))
        os.replace(pending_path(path), path)


def save_checkpoint(path: str | Path, state: dict[str, Any]) -> None:
    """Write ``state`` (tensors, numbers, strings, nested dicts/lists) atomically, with a SHA-256 of its
    bytes in front; the checkpoint it replaces becomes :func:`previous_path`."""
    path = Path(path)
    buf = io.BytesIO()
    torch.save(state, buf)
    payload = buf.getvalue()
    tmp = pending_path(path)
    write_bytes(tmp, MAGIC + hashlib.sha256(payload).digest() + payload)
    if path.exists():
        os.replace(path, previous_path(path))
    os.replace(tmp, path)


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """Read a checkpoint safely (``weights_only``: no code is unpickled) and check its digest; raises
    :class:`CheckpointError` naming the file if it is missing, corrupt or unreadable."""
    path = Path(path)
    if not path.exists():
        raise CheckpointError(f"no checkpoint at {path}")
    data = path.read_bytes()
    if data.startswith(MAGIC):
        digest, payload = data[len(MAGIC):len(MAGIC) + 32], data[len(MAGIC) + 32:]
        if hashlib.sha256(payload).digest() != digest:
            raise CheckpointError(f"checkpoint {path} is corrupt: its SHA-256 does not match its content")
    else:  # written before checkpoints carried a digest
        payload = data
    try:
        state = torch.load(io.BytesIO(payload), map_location="cpu", weights_only=True)
    except Exception as err:  # torch raises several types for a corrupt or unsafe file
        raise CheckpointError(f"cannot read checkpoint {path}: {torch_error(err)}") from err
    return state


def last_good_checkpoint(path: Path) -> tuple[dict[str, Any] | None, Path]:
    """The checkpoint at ``path`` if it reads and matches its digest, else the one before it (with a
    message on stderr); ``(None, path)`` if there is none; CheckpointError if neither is good."""
    errors = []
    for candidate in (path, previous_path(path)):
        if not candidate.exists():
            continue
        try:
            state = load_checkpoint(candidate)
        except CheckpointError as err:
            errors.append(str(err))
            continue
        if errors:
            print(f"pvp-hitl: {errors[0]}; resuming from the previous checkpoint {candidate}", file=sys.stderr)
        return state, candidate
    if errors:
        raise CheckpointError("; ".join(errors) + "; no good checkpoint is left")
    return None, path


def rng_state(rng: np.random.Generator) -> str:
    """A numpy generator's state as JSON (a checkpoint holds no pickled objects)."""
    return json.dumps(rng.bit_generator.state)


def set_rng_state(rng: np.random.Generator, state: str) -> None:
    rng.bit_generator.state = json.loads(state)


RUN_STATE_KEYS = frozenset({"config", "counters", "evals", "rngs", "env_next_index", "env_episode", "learner",
                            "buffers"})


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


def _differing_keys(a: dict[str, Any], b: dict[str, Any], prefix: str = "") -> list[str]:
    keys = []
    for key in sorted(set(a) | set(b)):
        x, y = a.get(key), b.get(key)
        if isinstance(x, dict) and isinstance(y, dict):
            keys += _differing_keys(x, y, f"{prefix}{key}.")
        elif x != y:
            keys.append(f"{prefix}{key}")
    return keys


def restore_run_state(state: dict[str, Any], *, where: Path, config: dict[str, Any], counters: dict[str, Any],
                      evals: list[dict[str, float]], env: NoviceEnv, human: Human, learner: Learner,
                      sampler: BalancedSampler, normalize: Any = None) -> None:
    """Load :func:`run_state` into the parts of a run (``counters`` and ``evals`` in place).

    ``normalize`` maps the checkpoint's config dict to what the running version makes of it (its new
    fields at their defaults), so a checkpoint of an earlier version resumes when nothing it set changed.
    """
    missing = RUN_STATE_KEYS - set(state) if isinstance(state, dict) else RUN_STATE_KEYS
    if missing:
        raise CheckpointError(f"checkpoint in {where} is not a run state (missing {', '.join(sorted(missing))})")
    saved = json.loads(state["config"])
    if normalize is not None:  # a checkpoint of an earlier version: its config with the fields added since
        try:
            saved = normalize(saved)
        except (ValueError, TypeError) as err:
            raise ValueError(f"checkpoint in {where} was written by a different configuration ({err})") from None
    differ = _differing_keys({**saved, "steps": None}, {**config, "steps": None})  # an extension changes steps
    if differ:
        raise ValueError(f"checkpoint in {where} was written by a different configuration "
                         f"(differs in {', '.join(differ[:5])})")
    if config["steps"] < json.loads(state["counters"])["step"]:
        raise ValueError(f"checkpoint in {where} is at step {json.loads(state['counters'])['step']}, "
                         f"beyond the run's {config['steps']} steps")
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


__all__ = ["CheckpointError", "complete_interrupted_save", "last_good_checkpoint", "load_checkpoint", "pending_path",
           "previous_path", "restore_run_state", "run_state", "save_checkpoint", "write_json"]
