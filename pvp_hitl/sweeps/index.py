"""The results index of a sweep, ``DIR/index.sqlite`` (its schema is described in :mod:`pvp_hitl.sweeps.spec`)."""

from __future__ import annotations

import json
import sqlite3
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import pandas as pd

STATUSES = ("pending", "running", "done", "failed")


@dataclass(frozen=True)
class Run:
    """One run of a sweep: its id, canonical config dict and the values of the axes."""

    id: str
    config: dict[str, Any]
    axes: dict[str, Any]


_SCHEMA = """
CREATE TABLE IF NOT EXISTS runs (
    id TEXT PRIMARY KEY, config TEXT NOT NULL, axes TEXT NOT NULL,
    status TEXT NOT NULL CHECK (status IN ('pending', 'running', 'done', 'failed')),
    attempts INTEGER NOT NULL DEFAULT 0, started_at TEXT, ended_at TEXT, duration REAL,
    worker TEXT, mode TEXT, error TEXT, summary TEXT);
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
"""


_COLUMNS = {"runs": ("id", "config", "axes", "status", "attempts", "started_at", "ended_at", "duration", "worker",
                     "mode", "error", "summary"),
            "meta": ("key", "value")}


def iso_time(t: float | None) -> str | None:
    return None if t is None else datetime.fromtimestamp(t, UTC).isoformat(timespec="milliseconds")


class Index:
    """The results index ``DIR/index.sqlite``; one writer (the driver), any number of readers."""

    def __init__(self, path: str | Path, *, readonly: bool = False) -> None:
        path = Path(path)
        try:
            self._open(path, readonly)
        except sqlite3.DatabaseError as err:
            raise ValueError(f"the sweep index {path} is unreadable ({err}); move it away and re-run the sweep "
                             "command: finished runs are found again from their summary.json") from None

    def _open(self, path: Path, readonly: bool) -> None:
        if readonly:
            if not path.exists():
                raise ValueError(f"no sweep index at {path}")
            self.db = sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=30)
        else:
            self.db = sqlite3.connect(path, isolation_level=None, timeout=30)
            self.db.execute("PRAGMA journal_mode=WAL")
            self.db.execute("PRAGMA synchronous=NORMAL")
            self.db.executescript(_SCHEMA)
        self.db.row_factory = sqlite3.Row
        self._check_schema(path)

    def _check_schema(self, path: Path) -> None:
        """Refuse an index whose tables lack the columns of :data:`_SCHEMA` (another program's or version's)."""
        for table, wanted in _COLUMNS.items():
            have = {r[1] for r in self.db.execute(f"PRAGMA table_info({table})")}
            missing = [c for c in wanted if c not in have]
            if missing:
                self.db.close()
                what = f"no table {table}" if not have else f"table {table} lacks {', '.join(missing[:3])}" + \
                    (", ..." if len(missing) > 3 else "")
                raise ValueError(f"the sweep index {path} is not one pvp-hitl writes ({what}); move it away and re-run "
                                 "the sweep command: finished runs are found again from their summary.json")

    def close(self) -> None:
        self.db.close()

    def add(self, runs: list[Run], spec: dict[str, Any]) -> None:
        with self.db:
            self.db.execute("BEGIN")
            self.db.executemany("INSERT OR IGNORE INTO runs (id, config, axes, status) VALUES (?, ?, ?, 'pending')",
                                [(r.id, json.dumps(r.config, sort_keys=True), json.dumps(r.axes)) for r in runs])
            for key, value in (("spec", spec), ("axes", list(spec["axes"])), ("run_ids", [r.id for r in runs])):
                self.db.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)", (key, json.dumps(value)))

    def start(self, run: str) -> None:
        self.db.execute("UPDATE runs SET status = 'running', attempts = attempts + 1, started_at = ?, ended_at = NULL, "
                        "duration = NULL, error = NULL WHERE id = ?", (iso_time(time.time()), run))

    def update(self, run: str, **fields: Any) -> None:
        cols = ", ".join(f"{k} = ?" for k in fields)
        self.db.execute(f"UPDATE runs SET {cols} WHERE id = ?", (*fields.values(), run))

    def meta(self, key: str, default: Any = None) -> Any:
        row = self.db.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        return default if row is None else json.loads(row[0])

    def rows(self, ids: list[str] | None = None) -> dict[str, dict[str, Any]]:
        rows = {r["id"]: dict(r) for r in self.db.execute("SELECT * FROM runs")}
        return rows if ids is None else {i: rows[i] for i in ids if i in rows}

    def frame(self, ids: list[str] | None = None) -> pd.DataFrame:
        """The index as a DataFrame: one row per run, axis values as columns, summary parsed."""
        records = []
        for row in self.rows(ids).values():
            axes = json.loads(row["axes"])
            row["summary"] = json.loads(row["summary"]) if row["summary"] else None
            row["config"] = json.loads(row["config"])
            records.append({**row, **{k: v for k, v in axes.items() if k not in row}})
        return pd.DataFrame(records)


__all__ = ["STATUSES", "Index", "Run", "iso_time"]
