"""Fixtures of the paper_figures tests: hand-made run directories of the imperfect-human study, a
``config.toml`` and a ``summary.json`` as the committed small files hold them."""

import json
from pathlib import Path

import pytest
import tomli_w


def write_run(d: Path, algo: str = "pvp", seed: int = 0, human: dict | None = None, success: float = 0.5,
              final: float | None = None, rate: float = 0.1, wall: float = 360.0, task: str = "minigrid-fourroom",
              steps: int = 2000, total: int | None = None, digest: str | None = None) -> Path:
    """Write one finished (or, with ``total`` < ``steps``, unfinished) run into ``d``; returns ``d``."""
    d.mkdir(parents=True)
    config = {"task": task, "algo": algo, "steps": steps, "seed": seed, "human": {"kind": "simulated", **(human or {})}}
    (d / "config.toml").write_text(tomli_w.dumps(config))
    summary = {"algo": algo, "best_eval": {"success_rate": success, "selected_on": "val"},
               "final_eval": {"success_rate": success if final is None else final}, "intervention_rate": rate,
               "wall_time": wall, "total_steps": steps if total is None else total, "sha256": digest or str(d)}
    (d / "summary.json").write_text(json.dumps(summary))
    return d


@pytest.fixture
def study_run():
    """:func:`write_run`: write a hand-made study run directory."""
    return write_run
