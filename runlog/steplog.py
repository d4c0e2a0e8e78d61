"""The per-step log of a run (``steps.csv``): one row per environment step, flushed as it goes.

The columns are declared in :mod:`runlog.schema`; indicators are written as 0/1.
"""

from __future__ import annotations

import csv
import hashlib
import os
from pathlib import Path
from typing import Any

import numpy as np

from runlog.atomic import naming, replace_atomically
from runlog.manifest import prefix_digest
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


class _Hashed:
    """A text file whose every write also goes into a running SHA-256 of the bytes written."""

    def __init__(self, file: Any, digest: Any) -> None:
        self.file, self.digest = file, digest

    def write(self, text: str) -> int:
        self.digest.update(text.encode())
        return self.file.write(text)


class StepLogWriter:
    """Appends rows to ``steps.csv``; flushes at every episode end and on :meth:`flush`.

    The writer keeps the number of rows (:attr:`rows`) and a running SHA-256 of the file's bytes
    (:meth:`digest`), which a checkpoint stores so that a resumed run can tell a log that was cut or
    edited (:func:`verify_log`). :meth:`check_intact` raises if the file was deleted or replaced.

    Args:
        path: the CSV file; created with a header if missing, appended to otherwise.
        action_dim: None for a discrete task, else the action dimension.
    """

    def __init__(self, path: str | Path, action_dim: int | None) -> None:
        self.path = Path(path)
        self.action_dim = action_dim
        digest = hashlib.sha256()
        self.rows = -1  # the header is not a row
        if self.path.exists():
            with open(self.path, "rb") as f:
                for line in f:
                    digest.update(line)
                    self.rows += 1
        self._file = open(self.path, "a", newline="")  # noqa: SIM115 - closed in close()
        self._hashed = _Hashed(self._file, digest)
        self._writer = csv.writer(self._hashed)
        if self.rows < 0:
            self._writer.writerow(columns(action_dim))
            self.rows = 0
            self.flush()
        self._inode = os.fstat(self._file.fileno()).st_ino

    def write(self, record: dict, *, step: int, episode: int) -> None:
        with naming(self.path):  # a full disk names the log
            self._writer.writerow(record_to_row(record, step=step, episode=episode, action_dim=self.action_dim))
            self.rows += 1
            if record["terminated"] or record["truncated"]:
                self._file.flush()

    def digest(self) -> str:
        """SHA-256 (hex) of everything in the file so far, header included."""
        return self._hashed.digest.hexdigest()

    def check_intact(self) -> None:
        """Raise :class:`StepLogError` if ``path`` no longer is the file being written (deleted or replaced)."""
        try:
            same = os.stat(self.path).st_ino == self._inode
        except FileNotFoundError:
            same = False
        if not same:
            raise StepLogError(f"{self.path} was deleted or replaced while the run wrote it; the run stopped "
                               f"(its last checkpoint is kept)")

    def flush(self) -> None:
        if not self._file.closed:
            with naming(self.path):
                self._file.flush()
                os.fsync(self._file.fileno())

    def close(self) -> None:
        if not self._file.closed:
            try:
                self.flush()
            finally:
                self._file.close()


class StepLogError(ValueError):
    """A step log that does not hold what the run wrote (cut, edited, deleted)."""


def verify_log(path: str | Path, rows: int, digest: str | None) -> None:
    """Check that the step log at ``path`` starts with the header and ``rows`` rows whose SHA-256 is
    ``digest`` (what a checkpoint recorded); raise :class:`StepLogError` saying what differs."""
    path = Path(path)
    if not path.exists():
        raise StepLogError(f"{path} is missing but the checkpoint holds {rows} steps: the step log was deleted; "
                           "the run cannot be resumed (start it again into a new directory)")
    n, found = prefix_digest(path, rows)
    if n < rows:
        raise StepLogError(f"{path} holds {n} rows but the checkpoint holds {rows} steps: the step log "
                           "was cut; the run cannot be resumed (start it again into a new directory)")
    if digest is not None and found != digest:
        raise StepLogError(f"the first {rows} rows of {path} differ from what the run wrote (the checkpoint's "
                           "digest does not match): the log was edited; the run cannot be resumed")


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


__all__ = ["BASE_COLUMNS", "StepLogError", "StepLogWriter", "action_columns", "columns", "record_to_row",
           "truncate_log", "verify_log"]
