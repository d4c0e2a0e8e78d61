"""What a run recorded about its own files, and checking them against it (docs/design.md, "Runs"). No torch.

A finished run seals its ``summary.json``: :func:`seal` adds ``files`` (rows and SHA-256 of ``steps.csv``
and ``eval.csv``, SHA-256 of ``config.toml``, the tensor digests of ``weights.pt`` and ``best.pt``) and
``sha256``, the digest of the summary itself (every key but the timings, so identical runs seal alike).
:func:`read_summary` refuses a summary whose seal does not match; :func:`verify_logs` checks the logs and
the config against a sealed summary or, for a run killed before its summary, against what its last
checkpoint recorded (a ``record`` the torch side reads, see ``pvp_hitl.run.verify``); a run with neither is
unverifiable, which is said, not hidden. Comparing the seals of two runs of one config is
``runlog.compare``.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import tomllib
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

SEAL, FILES = "sha256", "files"
# how a run ran: outside the seal, so identical runs (alone or in a group) seal alike
UNSEALED = ("steps_per_second", "wall_time", "cpu_time", "cpu_scope", "group_size", "evaluations", "eval_wall_time",
            "cpus")
LOGS = ("config.toml", "steps.csv", "eval.csv")
WEIGHTS = ("weights.pt", "best.pt")


class EditedRunError(ValueError):
    """A run file differs from what the run recorded about it (edited, cut, replaced or deleted)."""


def file_sha256(path: str | Path) -> str:
    """SHA-256 (hex) of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def prefix_digest(path: str | Path, rows: int) -> tuple[int, str]:
    """``(n, sha256)`` of a CSV's header and its first ``rows`` rows (``n`` < ``rows`` when it holds fewer)."""
    h, n = hashlib.sha256(), -1
    with open(path, "rb") as f:
        for line in f:
            if n == rows:
                break
            h.update(line)
            n += 1
    return max(n, 0), h.hexdigest()


def csv_record(path: str | Path) -> dict[str, Any]:
    """``{"rows": data rows, "sha256": of the whole file}`` of a CSV log."""
    with open(path, "rb") as f:
        rows = sum(1 for _ in f) - 1
    return {"rows": max(rows, 0), "sha256": file_sha256(path)}


def summary_seal(summary: dict[str, Any]) -> str:
    """The digest a sealed summary carries under ``sha256``: canonical JSON of all but the seal and the timings."""
    body = {k: v for k, v in summary.items() if k not in (SEAL, *UNSEALED)}
    return hashlib.sha256(json.dumps(body, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def seal(summary: dict[str, Any], out: str | Path, weights: dict[str, str] | None = None) -> dict[str, Any]:
    """``summary`` with ``files`` (what ``out`` holds now: logs, config, the given weight digests) and its seal."""
    out = Path(out)
    files: dict[str, Any] = {}
    if (out / "config.toml").exists():
        files["config.toml"] = {"sha256": file_sha256(out / "config.toml")}
    for name in ("steps.csv", "eval.csv"):
        if (out / name).exists():
            files[name] = csv_record(out / name)
    for name, digest in (weights or {}).items():
        files[name] = {"tensors_sha256": digest}
    sealed = {**{k: v for k, v in summary.items() if k != SEAL}, FILES: files}
    return {**sealed, SEAL: summary_seal(sealed)}


def is_sealed(summary: dict[str, Any] | None) -> bool:
    return isinstance(summary, dict) and SEAL in summary and isinstance(summary.get(FILES), dict)


def read_summary(path: str | Path) -> dict[str, Any] | None:
    """A run's ``summary.json`` (None when there is none); ValueError naming the file when it is no JSON
    object, :class:`EditedRunError` when its seal does not match its content."""
    path = Path(path)
    if not path.is_file():
        return None
    try:
        summary = json.loads(path.read_bytes().decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ValueError(f"{path}: not valid JSON ({err})") from None
    if not isinstance(summary, dict):
        raise ValueError(f"{path}: expected a JSON object, found {type(summary).__name__}")
    if SEAL in summary and summary[SEAL] != summary_seal(summary):
        raise EditedRunError(f"{path} was edited: its content does not match the SHA-256 the run sealed it with")
    return summary


@dataclass
class Verification:
    """How a run's files were checked: ``source`` is what they were checked against (``""``: nothing)."""

    source: str = ""
    warnings: list[str] = field(default_factory=list)


def short_digest(digest: str | None) -> str:
    """A digest as messages show it: its first 12 hex digits (``none`` for a missing one)."""
    return "none" if digest is None else digest[:12] + "…"


def _against_summary(out: Path, files: dict[str, Any], names: Iterable[str]) -> list[str]:
    problems = []
    for name in names:
        rec, path = files.get(name), out / name
        if rec is None:
            continue  # the run had no such file (or an earlier version did not record it)
        if not path.is_file():
            problems.append(f"{path} is missing; summary.json records it (SHA-256 {short_digest(rec.get('sha256'))})")
            continue
        if "rows" in rec:
            got = csv_record(path)
            if got["rows"] != rec["rows"]:
                problems.append(f"{path} holds {got['rows']} rows but summary.json records {rec['rows']}: the file "
                                f"was {'cut' if got['rows'] < rec['rows'] else 'extended'} after the run finished")
                continue
            digest = got["sha256"]
        else:
            digest = file_sha256(path)
        if digest != rec.get("sha256"):
            problems.append(f"{path} differs from what the run wrote: SHA-256 {short_digest(digest)}, summary.json "
                            f"records {short_digest(rec.get('sha256'))}")
    return problems


def config_differences(path: Path, recorded: dict[str, Any], where: str) -> list[str]:
    """``config.toml`` against the config dict of a checkpoint (``steps`` aside: an extension changes it)."""
    try:
        data = tomllib.loads(path.read_bytes().decode("utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as err:
        return [f"{path}: cannot read it ({err})"]
    keys = _differing(data, recorded)
    if not keys:
        return []
    shown = "; ".join(f"{k}: {v[0]!r} in the file, {v[1]!r} in {where}" for k, v in list(keys.items())[:3])
    return [f"{path} differs from the configuration recorded in {where} ({shown})"]


def _differing(a: dict[str, Any], b: dict[str, Any], prefix: str = "") -> dict[str, tuple[Any, Any]]:
    out: dict[str, tuple[Any, Any]] = {}
    for key in sorted(set(a) | set(b)):
        if not prefix and key == "steps":
            continue
        x, y = a.get(key), b.get(key)
        if isinstance(x, dict) and isinstance(y, dict):
            out.update(_differing(x, y, f"{prefix}{key}."))
        elif x != y:
            out[f"{prefix}{key}"] = (x, y)
    return out


def _same_value(cell: str, value: Any) -> bool:
    if isinstance(value, str):
        return cell == value
    try:
        x = float(cell)
    except ValueError:
        return False
    y = float(value)
    return x == y or (math.isnan(x) and math.isnan(y))


def eval_rows_differences(path: Path, evals: list[dict[str, Any]], where: str) -> tuple[list[str], int]:
    """``eval.csv`` against the evaluation rows a checkpoint holds; returns the problems and how many rows
    follow the checkpoint's (written after it: not checked). A blank or short line is a problem, named."""
    if not path.is_file():
        return ([f"{path} is missing but {where} holds {len(evals)} evaluation rows"] if evals else []), 0
    with open(path, newline="", encoding="utf-8", errors="replace") as f:
        rows = list(csv.reader(f))
    if not rows:
        return ([f"{path} is empty but {where} holds {len(evals)} evaluation rows"] if evals else []), 0
    header, body = rows[0], rows[1:]
    for i, row in enumerate(body):
        if len(row) != len(header):
            what = "is blank" if not row else f"has {len(row)} fields, the header {len(header)}"
            return [f"{path}: line {i + 2} {what}"], 0
    if len(body) < len(evals):
        return [f"{path} holds {len(body)} rows but {where} holds {len(evals)}: the file was cut"], 0
    for i, (row, want) in enumerate(zip(body, evals, strict=False)):
        for col, cell in zip(header, row, strict=True):
            if col in want and not _same_value(cell, want[col]):
                return [f"{path}: line {i + 2}, column {col} holds {cell!r}, {where} {want[col]!r}: the file was "
                        "edited"], 0
    return [], len(body) - len(evals)


def _against_record(out: Path, record: dict[str, Any], names: Iterable[str]) -> tuple[list[str], list[str]]:
    where = record.get("source", "the checkpoint")
    problems, unverified = [], []
    names = set(names)
    if "config.toml" in names and record.get("config") is not None:
        problems += config_differences(out / "config.toml", record["config"], where)
    log = record.get("steps.csv")
    if "steps.csv" in names and log is not None:
        path = out / "steps.csv"
        if not path.is_file():
            problems.append(f"{path} is missing but {where} holds {log['rows']} steps")
        else:
            n, digest = prefix_digest(path, log["rows"])
            total = csv_record(path)["rows"]
            if n < log["rows"]:
                problems.append(f"{path} holds {n} rows but {where} holds {log['rows']} steps: the log was cut")
            elif log.get("sha256") is not None and digest != log["sha256"]:
                problems.append(f"the first {log['rows']} rows of {path} differ from what the run wrote ({where}'s "
                                "SHA-256 does not match): the log was edited")
            elif total > log["rows"]:
                unverified.append(f"rows {log['rows']}..{total - 1} of {path} were written after {where}: unverified")
    if "eval.csv" in names and record.get("evals") is not None:
        found, extra = eval_rows_differences(out / "eval.csv", record["evals"], where)
        problems += found
        if extra:
            unverified.append(f"the last {extra} rows of {out / 'eval.csv'} were written after {where}: unverified")
    return problems, unverified


def verify_logs(out: str | Path, *, summary: dict[str, Any] | None = None,
                record: Callable[[Path], dict[str, Any] | None] | None = None, allow_edited: bool = False,
                names: Iterable[str] = LOGS) -> Verification:
    """Check ``names`` of the run in ``out`` against its sealed ``summary``, else against ``record(out)`` (a
    killed run's checkpoint); raise :class:`EditedRunError` naming the first file that differs, or with
    ``allow_edited`` return it among the warnings. A run with neither record is unverifiable (a warning)."""
    out, names = Path(out), tuple(names)
    unverified: list[str] = []
    if is_sealed(summary):
        source, problems = "summary.json", _against_summary(out, summary[FILES], names)
    else:
        rec = record(out) if record is not None else None
        if rec is None:
            what = "summary.json is not sealed (an earlier version wrote it)" if summary is not None else \
                "no summary.json (the run did not finish)"
            tail = "" if record is not None else ", and its checkpoint is not read here (no torch)"
            return Verification("", [f"{out}: {what}{tail}: {', '.join(names)} cannot be verified"])
        source = rec.get("source", "checkpoint.pt")
        problems, unverified = _against_record(out, rec, names)
    if problems and not allow_edited:
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        raise EditedRunError(f"{problems[0]}{more}; --allow-edited goes on anyway")
    return Verification(source, [f"{p} (going on: --allow-edited)" for p in problems] + unverified)


__all__ = ["EditedRunError", "FILES", "LOGS", "SEAL", "UNSEALED", "Verification", "WEIGHTS",
           "config_differences", "csv_record", "eval_rows_differences", "file_sha256",
           "is_sealed", "prefix_digest", "read_summary", "seal", "short_digest", "summary_seal", "verify_logs"]
