"""The observations of a run (``run.log_observations``): ``observations.bin`` plus ``observations.json``.

Row k of the binary file is one observation (dtype and shape in the JSON sidecar): each episode
contributes the observation before each of its steps and, at its end, the final one, so an episode
of T steps has T + 1 rows, in the order of ``steps.csv``. Written as the run goes (flushed with the
step log), truncated to a checkpoint's row count on resume. No torch here.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from runlog.atomic import write_json

BIN, META = "observations.bin", "observations.json"


class ObservationLog:
    """Appends observations to ``DIR/observations.bin``.

    Args:
        out: the run directory.
        dtype, shape: of one observation (checked against an existing file's sidecar).
    """

    def __init__(self, out: str | Path, dtype: Any, shape: tuple[int, ...]) -> None:
        out = Path(out)
        self.dtype, self.shape = np.dtype(dtype), tuple(int(n) for n in shape)
        self.row_bytes = int(self.dtype.itemsize * int(np.prod(self.shape)))
        meta = {"dtype": self.dtype.str, "shape": list(self.shape)}
        if (out / META).exists():
            saved = json.loads((out / META).read_text())
            if saved != meta:
                raise ValueError(f"{out / META} describes {saved}, this run's observations are {meta}")
        else:
            write_json(out / META, meta)
        self.path = out / BIN
        self._file = open(self.path, "ab")  # noqa: SIM115 - closed in close()
        self.rows = self._file.tell() // self.row_bytes

    def write(self, obs: Any) -> None:
        self._file.write(np.ascontiguousarray(obs, dtype=self.dtype).tobytes())
        self.rows += 1

    def flush(self) -> None:
        if not self._file.closed:
            self._file.flush()
            os.fsync(self._file.fileno())

    def close(self) -> None:
        if not self._file.closed:
            self.flush()
            self._file.close()


def truncate_observations(out: str | Path, rows: int) -> None:
    """Keep the first ``rows`` observations (what a checkpoint had written); ValueError if fewer are there."""
    out = Path(out)
    meta = json.loads((out / META).read_text())
    row_bytes = np.dtype(meta["dtype"]).itemsize * int(np.prod(meta["shape"]))
    size = (out / BIN).stat().st_size if (out / BIN).exists() else 0
    if size < rows * row_bytes:
        raise ValueError(f"{out / BIN} holds {size // row_bytes} observations, the checkpoint {rows}: it was cut")
    os.truncate(out / BIN, rows * row_bytes)


def read_observations(out: str | Path) -> np.ndarray:
    """All logged observations of the run in ``out``, shape ``(rows, *shape)`` (a read-only memory map)."""
    out = Path(out)
    if not (out / META).exists():
        raise ValueError(f"{out} has no logged observations: train with run.log_observations = true "
                         "(--set run.log_observations=true)")
    meta = json.loads((out / META).read_text())
    return np.memmap(out / BIN, dtype=np.dtype(meta["dtype"]), mode="r").reshape(-1, *meta["shape"])
