"""Training logs beyond the run directory's CSVs: TensorBoard (``run.tensorboard``).

What is logged, every ``run.log_every`` steps: each loss term the learner returns (mean over the
gradient steps since the last log), and the takeover rate; at every evaluation its metrics and the
mean proxy Q of the human's and the novice's actions; at the end the resolved config as hparams
with the final metrics. Nothing is collected when no logger is on.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch


class TensorBoardLogger:
    """A ``SummaryWriter`` in ``DIR/tb`` (needs the ``tensorboard`` extra)."""

    def __init__(self, out: Path) -> None:
        try:
            from torch.utils.tensorboard import SummaryWriter
        except ImportError as err:
            raise RuntimeError("--tensorboard needs the extra: pip install 'pvp-hitl[tensorboard]'") from err
        self.writer = SummaryWriter(str(out / "tb"))
        self._sums: dict[str, torch.Tensor] = {}
        self._count = 0

    def add_terms(self, terms: dict[str, torch.Tensor]) -> None:
        """Accumulate one update's loss terms (tensors; no sync with the values until :meth:`flush_terms`)."""
        for name, value in terms.items():
            self._sums[name] = self._sums[name] + value.detach() if name in self._sums else value.detach().clone()
        self._count += 1

    def flush_terms(self, step: int) -> None:
        for name, total in self._sums.items():
            self.writer.add_scalar(f"loss/{name}", float(total) / self._count, step)
        self._sums, self._count = {}, 0

    def scalar(self, name: str, value: float, step: int) -> None:
        self.writer.add_scalar(name, value, step)

    def hparams(self, config: dict[str, Any], metrics: dict[str, float]) -> None:
        flat = {}
        for key, value in config.items():
            if isinstance(value, dict):
                flat.update({f"{key}.{k}": v for k, v in value.items()})
            else:
                flat[key] = value
        flat = {k: (v if isinstance(v, int | float | str | bool) else str(v)) for k, v in flat.items()}
        self.writer.add_hparams(flat, {f"hparam/{k}": v for k, v in metrics.items()}, run_name=".")

    def close(self) -> None:
        self.writer.close()
