"""Test helper: tiny sweep specs (150 MiniGrid steps a run) and what the sweep tests read back from their runs."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from pvp_hitl.run.trainer import TIMING_KEYS

TINY = {
    "task": "minigrid-empty", "steps": 150,
    "learner": {"batch_size": 32, "learning_starts": 20, "gradient_steps": 1},
    "eval": {"every": 0, "episodes": 2},
    "run": {"progress": False, "checkpoint_every": 100},
}


GRID = {"human.epsilon": [0.0, 0.1], "algo": ["pvp", "dqn"], "seed": [0, 1]}


def spec(axes, exclude=(), **base) -> dict:
    return {"base": {**TINY, **base}, "axes": axes, "exclude": list(exclude)}


def toml_spec(path: Path, axes: dict, **base) -> Path:
    b = {**TINY, **base}
    lines = ["[base]"] + [f"{k} = {json.dumps(v)}" for k, v in b.items() if not isinstance(v, dict)]
    for table in ("learner", "eval", "run"):
        lines += [f"[base.{table}]"] + [f"{k} = {json.dumps(v)}" for k, v in b[table].items()]
    lines += ["[axes]"] + [f'"{k}" = {json.dumps(v)}' for k, v in axes.items()]
    path.write_text("\n".join(lines) + "\n")
    return path


def steps_logged(run_dir: Path) -> list[int]:
    return list(pd.read_csv(run_dir / "steps.csv").step)


def drop_timing(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in TIMING_KEYS}

