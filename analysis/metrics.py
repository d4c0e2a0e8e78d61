"""The paper's Table-1 columns from a run directory, computed in one place.

Training-time columns come from the step log (``steps.csv``):

* ``human_data_usage``  -- human-involved transitions, sum of ``intervene``;
* ``total_data_usage``  -- all transitions (rows of the log);
* ``intervention_rate`` -- their ratio (the paper's "overall intervention rate");
* ``total_safety_cost`` -- sum of ``cost`` during training (cost steps);
* ``crash_events`` -- the onsets of cost within an episode (a step with cost after one without): the
  paper's "number of crashes".

Test-time columns come from the final test-split row of ``eval.csv`` (the evaluation at the largest training
step): ``test_episodic_return``, ``test_episodic_cost``, ``test_success_rate``,
``test_route_completion``; they are NaN when the run has no evaluation.

When ``summary.json`` exists its counters are compared with the log; disagreements are listed under
``mismatches`` (the log wins).

:func:`human_share` gives the human data over training instead of in total: the step log cut into windows.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
import pandas as pd

from analysis.runs import Run, as_run, test_rows
from runlog.counters import crash_onsets

TABLE_COLUMNS: tuple[str, ...] = (
    "human_data_usage",
    "total_data_usage",
    "intervention_rate",
    "total_safety_cost",
    "crash_events",
    "test_episodic_return",
    "test_episodic_cost",
    "test_success_rate",
    "test_route_completion",
)
_EVAL_MAP = {
    "test_episodic_return": "episodic_return",
    "test_episodic_cost": "episodic_cost",
    "test_success_rate": "success_rate",
    "test_route_completion": "route_completion",
}


def _close(a: float, b: float) -> bool:
    return math.isclose(float(a), float(b), rel_tol=1e-6, abs_tol=1e-9)


def training_metrics(run: str | os.PathLike[str] | Run) -> dict[str, Any]:
    """Table-1 metrics of one run (a directory or a loaded :class:`~analysis.runs.Run`)."""
    run = as_run(run)
    steps = run.steps
    if "cost" not in steps.columns:
        raise ValueError(f"{run.path}: steps.csv has no column cost (needed for total_safety_cost)")
    human = int(steps["intervene"].sum())
    total = int(len(steps))
    cost = float(pd.to_numeric(steps["cost"], errors="raise").sum())
    crashes = int(crash_onsets(pd.to_numeric(steps["cost"], errors="raise").to_numpy(),
                               steps["episode"].to_numpy()).sum())  # the run's own rule (runlog.counters)
    out: dict[str, Any] = {
        "run": run.name,
        "task": run.config.get("task"),
        "algo": run.config.get("algo"),
        "seed": run.config.get("seed"),
        "human_data_usage": human,
        "total_data_usage": total,
        "intervention_rate": human / total if total else float("nan"),
        "total_safety_cost": cost,
        "crash_events": crashes,
        "eval_step": None,
    }
    final = None
    tests = None if run.eval is None else test_rows(run.eval)
    if tests is not None and len(tests):
        final = tests.iloc[-1]
        out["eval_step"] = int(final["step"])
    for key, col in _EVAL_MAP.items():
        out[key] = float(final[col]) if final is not None else float("nan")

    mismatches = []
    if run.summary is not None:
        for key, ours in (("total_steps", total), ("human_steps", human),
                          ("intervention_rate", out["intervention_rate"]), ("total_safety_cost", cost),
                          ("crash_events", crashes)):
            theirs = run.summary.get(key)
            if isinstance(theirs, int | float) and not _close(theirs, ours):
                mismatches.append(f"summary.json {key}={theirs} but the step log gives {ours}")
    out["mismatches"] = mismatches
    return out


def metrics_table(runs: Iterable[str | os.PathLike[str] | Run],
                  group_by: Sequence[str] = ("task", "algo")) -> pd.DataFrame:
    """Mean and std over seeds of :data:`TABLE_COLUMNS`, one row per group.

    Columns: the ``group_by`` keys, ``n_runs``, then ``{metric}_mean`` and ``{metric}_std`` (std with
    ddof=1; NaN for a single run).
    """
    rows = [training_metrics(r) for r in runs]
    if not rows:
        raise ValueError("metrics_table: no runs given")
    df = pd.DataFrame(rows)
    keys = list(group_by)
    for k in keys:
        if k not in df.columns:
            raise ValueError(f"metrics_table: unknown group_by key {k!r}")
        df[k] = df[k].fillna("")
    grouped = df.groupby(keys, sort=True, dropna=False)
    out = grouped.size().rename("n_runs").to_frame()
    for col in TABLE_COLUMNS:
        values = grouped[col]
        out[f"{col}_mean"] = values.mean()
        out[f"{col}_std"] = values.std(ddof=1)
    return out.reset_index().replace({np.inf: np.nan})


#: the step-log columns :func:`human_share` reads
SHARE_COLUMNS: tuple[str, ...] = ("step", "intervene", "takeover_start", "violation_human")


def human_share(steps: pd.DataFrame, windows: int = 10) -> pd.DataFrame:
    """The human data over training: the step log ``steps`` cut into ``windows`` consecutive windows of
    (nearly) equal rows, one row each with ``step_end`` (its last step + 1), ``human_share`` (the fraction of
    its steps in human control, the mean of ``intervene``), ``takeovers`` (the sum of ``takeover_start``) and
    ``human_violation`` (the fraction of its human-control steps whose human action violates the intent, the
    windowed ε̂; NaN when the human never had control in it)."""
    if missing := [col for col in SHARE_COLUMNS if col not in steps.columns]:
        raise ValueError(f"human_share: the step log has no column {missing[0]!r}")
    if isinstance(windows, bool) or not isinstance(windows, int) or not 1 <= windows <= len(steps):
        raise ValueError(f"human_share: windows must be an int from 1 to the log's {len(steps)} rows, got {windows!r}")
    rows = []
    for part in np.array_split(np.arange(len(steps)), windows):
        w = steps.iloc[part]
        control = w["intervene"].to_numpy(dtype=float)
        violated = w["violation_human"].to_numpy(dtype=float)[control > 0]
        rows.append({"step_end": int(w["step"].iloc[-1]) + 1, "human_share": float(control.mean()),
                     "takeovers": int(w["takeover_start"].sum()),
                     "human_violation": float(violated.mean()) if len(violated) else float("nan")})
    return pd.DataFrame(rows, columns=["step_end", "human_share", "takeovers", "human_violation"])
