"""Test helper: the rows of a sweep's ``index.sqlite``, read-only."""

from __future__ import annotations

import sqlite3
from pathlib import Path


def index_rows(out: Path) -> dict[str, dict]:
    """Every row of the ``runs`` table of ``out/index.sqlite``, by run id."""
    db = sqlite3.connect(f"file:{out / 'index.sqlite'}?mode=ro", uri=True)
    db.row_factory = sqlite3.Row
    try:
        return {r["id"]: dict(r) for r in db.execute("SELECT * FROM runs")}
    finally:
        db.close()
