"""Checking a run's files where torch is at hand (docs/design.md, "Runs"): the seal a finished run writes
into ``summary.json`` (:func:`sealed_summary`), what a killed run's last checkpoint recorded about its
logs (:func:`checkpoint_record`, for :func:`runlog.manifest.verify_logs`), and the weights a policy is
loaded from (:func:`verified_weights`)."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import torch

from pvp_hitl.run.checkpoint import CheckpointError, load_checkpoint
from pvp_hitl.run.weights import load_weights_file, weights_digest
from runlog.manifest import FILES, EditedRunError, Verification, is_sealed, read_summary, seal, verify_logs


def sealed_summary(summary: dict[str, Any], out: Path, final_digest: str) -> dict[str, Any]:
    """``summary`` sealed with the digests of ``out``'s logs, config, ``weights.pt`` and ``best.pt`` (checked)."""
    weights = {"weights.pt": final_digest}
    if (out / "best.pt").exists():
        best = load_weights_file(out / "best.pt")[1]
        if best is not None:
            weights["best.pt"] = best
    return seal(summary, out, weights)


def checkpoint_record(out: Path) -> dict[str, Any] | None:
    """What the checkpoint of the run in ``out`` recorded: its config, its step log's rows and SHA-256 and its
    evaluations (None without a readable checkpoint)."""
    path = out / "checkpoint.pt"
    if not path.exists():
        return None
    try:
        state = load_checkpoint(path)
        log = state.get("log", {})
        return {"source": str(path), "config": json.loads(state["config"]), "evals": json.loads(state["evals"]),
                "steps.csv": {"rows": int(log["rows"]), "sha256": log.get("sha256")} if "rows" in log else None}
    except (CheckpointError, KeyError, TypeError, AttributeError, ValueError):
        return None


def verify_run(out: Path, *, names: tuple[str, ...], allow_edited: bool = False) -> tuple[dict | None, Verification]:
    """The run's (sealed) summary and the check of ``names`` against it or its checkpoint."""
    summary = read_summary(out / "summary.json")
    return summary, verify_logs(out, summary=summary, record=checkpoint_record, allow_edited=allow_edited,
                                names=names)


def verified_weights(out: Path, name: str, summary: dict[str, Any] | None,
                     allow_edited: bool = False) -> tuple[dict[str, torch.Tensor], list[str]]:
    """The tensors of ``out/name`` (``weights.pt``, ``best.pt``), checked against their own digest and against
    the one the sealed summary recorded; returns them with the warnings (unverified, or allowed edits)."""
    path = out / name
    weights, carried = load_weights_file(path)
    recorded = summary[FILES].get(name, {}).get("tensors_sha256") if is_sealed(summary) else None
    warnings = []
    if recorded is not None and (carried or weights_digest(weights)) != recorded:
        message = (f"{path} is not the file the run wrote: its tensors' SHA-256 differs from the one summary.json "
                   "records")
        if not allow_edited:
            raise EditedRunError(f"{message}; --allow-edited goes on anyway")
        warnings.append(f"{message} (going on: --allow-edited)")
    elif carried is None and recorded is None:
        warnings.append(f"{path} carries no digest (written by an earlier version): unverified")
    return weights, warnings


def warn(prog: str, warnings: list[str]) -> None:
    """Each warning as one line on stderr."""
    for w in warnings:
        print(f"{prog}: warning: {w}", file=sys.stderr)


__all__ = ["checkpoint_record", "sealed_summary", "verified_weights", "verify_run", "warn"]
