"""The per-step log of a run (``steps.csv``): one row per environment step, flushed as it goes.

Columns: ``step, episode, t, intervene, takeover_start, violation_novice, violation_human,
violation_behavior, reward, cost, terminated, truncated, success`` then the actions —
``action_novice, action_human, action_behavior`` for a discrete task, or
``action_novice_0, action_novice_1, …`` (one column per dimension) for a continuous one.
Indicators are written as 0/1.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path
from typing import Any

import numpy as np

BASE_COLUMNS = (
    "step",
    "episode",
    "t",
    "intervene",
    "takeover_start",
    "violation_novice",
    "violation_human",
    "violation_behavior",
    "reward",
    "cost",
    "terminated",
    "truncated",
    "success",
)
_FLAGS = BASE_COLUMNS[3:8] + BASE_COLUMNS[10:]
_ACTIONS = ("action_novice", "action_human", "action_behavior")


def action_columns(action_dim: int | None) -> list[str]:
    """Action column names: one per actor for discrete tasks (``action_dim=None``), else one per dim."""
    if action_dim is None:
        return list(_ACTIONS)
    return [f"{name}_{i}" for name in _ACTIONS for i in range(action_dim)]


def columns(action_dim: int | None) -> list[str]:
    return [*BASE_COLUMNS, *action_columns(action_dim)]


def record_to_row(record: dict, *, step: int, episode: int, action_dim: int | None) -> list[Any]:
    """Flatten one step record of :class:`~pvp_hitl.envs.shared_control.SharedControl` into a row."""
    row: list[Any] = [step, episode, record["t"]]
    for key in BASE_COLUMNS[3:]:
        value = record[key]
        row.append(int(value) if key in _FLAGS else float(value))
    for key in _ACTIONS:
        value = record[key]
        if action_dim is None:
            row.append(int(value))
        else:
            row.extend(float(v) for v in np.asarray(value).reshape(-1))
    return row


class StepLogWriter:
    """Appends rows to ``steps.csv``; flushes at every episode end and on :meth:`flush`.

    Args:
        path: the CSV file; created with a header if missing, appended to otherwise.
        action_dim: None for a discrete task, else the action dimension.
    """

    def __init__(self, path: str | Path, action_dim: int | None) -> None:
        self.path = Path(path)
        self.action_dim = action_dim
        new = not self.path.exists() or self.path.stat().st_size == 0
        self._file = open(self.path, "a", newline="")  # noqa: SIM115 - closed in close()
        self._writer = csv.writer(self._file)
        if new:
            self._writer.writerow(columns(action_dim))
            self.flush()

    def write(self, record: dict, *, step: int, episode: int) -> None:
        self._writer.writerow(record_to_row(record, step=step, episode=episode, action_dim=self.action_dim))
        if record["terminated"] or record["truncated"]:
            self._file.flush()

    def flush(self) -> None:
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        if not self._file.closed:
            self.flush()
            self._file.close()


def truncate_log(path: str | Path, keep_steps: int) -> None:
    """Keep the header and the first ``keep_steps`` rows of a step log (used when resuming from a
    checkpoint taken after ``keep_steps`` steps); the file is replaced atomically."""
    path = Path(path)
    tmp = path.with_suffix(".csv.tmp")
    with open(path, newline="") as src, open(tmp, "w", newline="") as dst:
        for i, line in enumerate(src):
            if i > keep_steps:
                break
            dst.write(line)
        dst.flush()
        os.fsync(dst.fileno())
    os.replace(tmp, path)
