"""Training logs beyond the run directory's CSVs: TensorBoard (``run.tensorboard``) and Weights & Biases
in offline mode (``run.wandb``: ``DIR/wandb``, synced later with ``wandb sync``; the ``wandb`` extra).

What is logged, every ``run.log_every`` steps: each loss term the learner returns (mean over the
gradient steps since the last log), and the takeover rate; at every evaluation its metrics and the
mean proxy Q of the human's and the novice's actions; at the end the resolved config as hparams
with the final metrics. Nothing is collected when no logger is on.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch


class _Accumulating:
    """Loss terms summed as tensors between logs (no host sync per update)."""

    def __init__(self) -> None:
        self._sums: dict[str, torch.Tensor] = {}
        self._count = 0

    def add_terms(self, terms: dict[str, torch.Tensor]) -> None:
        """Accumulate one update's loss terms (tensors; no sync with the values until :meth:`flush_terms`)."""
        for name, value in terms.items():
            self._sums[name] = self._sums[name] + value.detach() if name in self._sums else value.detach().clone()
        self._count += 1

    def flush_terms(self, step: int) -> None:
        for name, total in self._sums.items():
            self.scalar(f"loss/{name}", float(total) / self._count, step)
        self._sums, self._count = {}, 0

    def scalar(self, name: str, value: float, step: int) -> None:
        raise NotImplementedError


def flat_config(config: dict[str, Any]) -> dict[str, Any]:
    """``{"learner": {"lr": 1e-4}}`` -> ``{"learner.lr": 1e-4}`` (lists as strings)."""
    flat = {}
    for key, value in config.items():
        if isinstance(value, dict):
            flat.update({f"{key}.{k}": v for k, v in value.items()})
        else:
            flat[key] = value
    return {k: (v if isinstance(v, int | float | str | bool) else str(v)) for k, v in flat.items()}


class TensorBoardLogger(_Accumulating):
    """A ``SummaryWriter`` in ``DIR/tb`` (needs the ``tensorboard`` extra)."""

    def __init__(self, out: Path) -> None:
        try:
            from torch.utils.tensorboard import SummaryWriter
        except ImportError as err:
            raise RuntimeError("--tensorboard needs the extra: pip install 'pvp-hitl[tensorboard]'") from err
        super().__init__()
        self.writer = SummaryWriter(str(out / "tb"))

    def scalar(self, name: str, value: float, step: int) -> None:
        self.writer.add_scalar(name, value, step)

    def hparams(self, config: dict[str, Any], metrics: dict[str, float]) -> None:
        self.writer.add_hparams(flat_config(config), {f"hparam/{k}": v for k, v in metrics.items()}, run_name=".")

    def close(self) -> None:
        self.writer.close()


class WandbLogger(_Accumulating):
    """A Weights & Biases run in offline mode under ``DIR/wandb`` (needs the ``wandb`` extra)."""

    def __init__(self, out: Path, config: dict[str, Any]) -> None:
        super().__init__()
        try:
            import wandb
        except ImportError as err:
            raise RuntimeError("run.wandb needs the extra: pip install 'pvp-hitl[wandb]'") from err
        self.run = wandb.init(mode="offline", dir=str(out), project="pvp-hitl", name=out.name,
                              config=flat_config(config), reinit="finish_previous")

    def scalar(self, name: str, value: float, step: int) -> None:
        self.run.log({name: value}, step=step)

    def hparams(self, config: dict[str, Any], metrics: dict[str, float]) -> None:
        self.run.summary.update(metrics)

    def close(self) -> None:
        self.run.finish()


class Loggers:
    """Every logger a run asked for, called together (none: the trainer keeps ``None`` instead)."""

    def __init__(self, loggers: list[Any]) -> None:
        self.loggers = loggers

    def add_terms(self, terms: dict[str, torch.Tensor]) -> None:
        for logger in self.loggers:
            logger.add_terms(terms)

    def flush_terms(self, step: int) -> None:
        for logger in self.loggers:
            logger.flush_terms(step)

    def scalar(self, name: str, value: float, step: int) -> None:
        for logger in self.loggers:
            logger.scalar(name, value, step)

    def hparams(self, config: dict[str, Any], metrics: dict[str, float]) -> None:
        for logger in self.loggers:
            logger.hparams(config, metrics)

    def close(self) -> None:
        for logger in self.loggers:
            logger.close()


def make_loggers(out: Path, config: dict[str, Any], *, tensorboard: bool, wandb: bool) -> Loggers | None:
    """The loggers of a run's ``[run]`` table, or None when it asks for none."""
    loggers = ([TensorBoardLogger(out)] if tensorboard else []) + ([WandbLogger(out, config)] if wandb else [])
    return Loggers(loggers) if loggers else None
