"""The per-step log of a run (``steps.csv``): one row per environment step, flushed as it goes.

The columns are declared in :mod:`runlog.schema`; indicators are written as 0/1.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path
from typing import Any

import numpy as np

from runlog.atomic import replace_atomically
from runlog.schema import ACTIONS, BASE_COLUMNS, INDICATORS, SCALAR_COLUMNS, action_columns, columns

_FLAGS = frozenset(INDICATORS)


def record_to_row(record: dict, *, step: int, episode: int, action_dim: int | None) -> list[Any]:
    """Flatten one step record of :class:`~pvp_hitl.envs.shared_control.SharedControl` into a row."""
    row: list[Any] = [step, episode, record["t"]]
    for key in SCALAR_COLUMNS[1:]:
        value = record[key]
        row.append(int(value) if key in _FLAGS else float(value))
    for key in ACTIONS:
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

    def write(dst: Any) -> None:
        with open(path, "rb") as src:
            for i, line in enumerate(src):
                if i > keep_steps:
                    break
                dst.write(line)

    replace_atomically(path, write)


__all__ = ["BASE_COLUMNS", "StepLogWriter", "action_columns", "columns", "record_to_row", "truncate_log"]
