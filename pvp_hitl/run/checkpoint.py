"""Atomic files: checkpoints (torch, loaded with ``weights_only=True``) and JSON.

A checkpoint is written to a temporary file in the same directory, fsync'ed, and moved over the
old one with ``os.replace``: a crash leaves either the old checkpoint or the new one, never a torn
file. Loading never unpickles code: random-generator states travel as JSON strings.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import torch


def _replace_atomically(path: Path, write: Any) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        write(f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def save_checkpoint(path: str | Path, state: dict[str, Any]) -> None:
    """Write ``state`` (tensors, numbers, strings, nested dicts/lists) atomically."""
    _replace_atomically(Path(path), lambda f: torch.save(state, f))


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """Read a checkpoint safely; raises ValueError naming the file if it cannot be read."""
    path = Path(path)
    if not path.exists():
        raise ValueError(f"no checkpoint at {path}")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # torch raises several types for a corrupt or unsafe file
        raise ValueError(f"cannot read checkpoint {path}: {err}") from err


def write_json(path: str | Path, data: Any) -> None:
    """Write JSON atomically."""
    text = json.dumps(data, indent=2, sort_keys=True).encode()
    _replace_atomically(Path(path), lambda f: f.write(text))
