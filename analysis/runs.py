"""Load a run directory and validate its per-step log.

A run directory (written by the training loop, or by hand) holds:

* ``config.toml``  -- required; top-level ``task``, ``algo``, ``steps``, ``seed``; tables ``[human]``
  (``kind``, ``epsilon``, ``kappa``, ``delay``, ``release_after``, ``profile``) and ``[learner]``
  (``gamma``, default 0.99, and other hyper-parameters);
* ``steps.csv``    -- required; one row per environment step (see :data:`STEP_COLUMNS`);
* ``eval.csv``     -- optional; one row per evaluation;
* ``summary.json`` -- optional; a finished run seals into it the digests of the files above, which
  :func:`load_run` checks (:mod:`runlog.manifest`).

Nothing here imports torch or :mod:`pvp_hitl`: a log from any learner, or a hand-made
:class:`pandas.DataFrame`, goes through :func:`validate_steps` and the rest of :mod:`analysis`.
"""

from __future__ import annotations

import math
import os
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from analysis.steps import drop_incomplete_last, last_episode_complete, validate_steps
from runlog.checks import check_count, check_probability
from runlog.manifest import EditedRunError, read_summary, verify_logs
from runlog.schema import BASE_COLUMNS, BOUND_COLUMNS

#: Columns every ``steps.csv`` of a run directory must have (the action columns are not checked).
STEP_COLUMNS: tuple[str, ...] = BASE_COLUMNS
EVAL_COLUMNS: tuple[str, ...] = (
    "step",
    "success_rate",
    "episodic_return",
    "episodic_cost",
    "route_completion",
)
DEFAULT_GAMMA = 0.99


@dataclass
class Run:
    """One loaded run directory.

    Attributes:
        path: the directory.
        config: the parsed ``config.toml``.
        steps: the validated per-step log, sorted by ``step``.
        eval: ``eval.csv`` sorted by ``step``, or None when the run has none.
        summary: ``summary.json``, or None when the run has none.
        verified_by, warnings: see :func:`load_run`.
    """

    path: Path
    config: dict[str, Any]
    steps: pd.DataFrame
    eval: pd.DataFrame | None = None
    summary: dict[str, Any] | None = None
    name: str = field(default="")
    verified_by: str = ""  # what the files were checked against: summary.json, a checkpoint, or "" (nothing)
    warnings: list[str] = field(default_factory=list)  # what is unverified, or was edited and allowed

    def __post_init__(self) -> None:
        if not self.name:
            self.name = self.path.name

    # -- config accessors (validated in load_run) ---------------------------------------------
    @property
    def human(self) -> dict[str, Any]:
        return dict(self.config.get("human", {}))

    @property
    def gamma(self) -> float:
        return float(self.config.get("learner", {}).get("gamma", DEFAULT_GAMMA))


def check_gamma(gamma: Any, *, source: str = "gamma") -> float:
    """Return ``gamma`` as a float, or raise ValueError unless 0 < gamma < 1."""
    try:
        g = float(gamma)
    except (TypeError, ValueError):
        raise ValueError(f"{source} must be a number in (0, 1), got {gamma!r}") from None
    if isinstance(gamma, bool) or not (0.0 < g < 1.0):
        raise ValueError(f"{source} must be in the open interval (0, 1), got {gamma!r}")
    return g


def _check_config(config: dict[str, Any], path: Path) -> None:
    """Validate the keys of ``config.toml`` that the analysis reads."""
    where = f"{path}"
    human = config.get("human", {})
    learner = config.get("learner", {})
    if not isinstance(human, dict):
        raise ValueError(f"{where}: [human] must be a table")
    if not isinstance(learner, dict):
        raise ValueError(f"{where}: [learner] must be a table")
    for key in ("epsilon", "kappa"):
        if key in human:
            check_probability(f"{where}: human.{key}", human[key])
    for key in ("delay", "release_after"):
        if key in human:
            check_count(f"{where}: human.{key}", human[key], 0)
    if "kind" in human and human["kind"] not in ("simulated", "keyboard", "gamepad"):
        raise ValueError(
            f"{where}: human.kind must be 'simulated', 'keyboard' or 'gamepad', got {human['kind']!r}"
        )
    if "gamma" in learner:
        check_gamma(learner["gamma"], source=f"{where}: learner.gamma")


def _read_config(path: Path) -> dict[str, Any]:
    cfg_path = path / "config.toml"
    if not cfg_path.is_file():
        raise FileNotFoundError(f"run directory {path} has no config.toml")
    try:
        with cfg_path.open("rb") as fh:
            config = tomllib.load(fh)
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ValueError(f"{cfg_path}: not valid TOML ({exc})") from None
    _check_config(config, cfg_path)
    return config


def _read_csv(path: Path) -> pd.DataFrame:
    try:
        return pd.read_csv(path)
    except pd.errors.EmptyDataError:
        raise ValueError(f"{path}: the file is empty") from None
    except (UnicodeDecodeError, pd.errors.ParserError) as exc:
        raise ValueError(f"{path}: not a readable CSV ({str(exc).strip().splitlines()[0]})") from None


def numeric_columns(df: pd.DataFrame, columns: tuple[str, ...] | list[str], source: str) -> pd.DataFrame:
    """``df`` with ``columns`` (those present) as numbers; ValueError naming the column, row and cell that is not."""
    df = df.copy()
    for col in columns:
        if col not in df.columns or pd.api.types.is_numeric_dtype(df[col]):
            continue
        values = pd.to_numeric(df[col], errors="coerce")
        bad = values.isna() & df[col].notna()
        if bad.any():
            row = int(np.flatnonzero(bad.to_numpy())[0])
            raise ValueError(f"{source}: column {col}, row {row}: {df[col].iloc[row]!r} is not a number")
        df[col] = values
    return df


def load_run(path: str | os.PathLike[str], *, allow_gaps: bool = False, allow_edited: bool = False,
             checkpoint_record: Callable[[Path], dict[str, Any] | None] | None = None) -> Run:
    """Load and validate the run directory ``path``; its step log must hold steps 0…N−1 and, when the
    run finished, ``summary.json``'s ``total_steps`` rows (``allow_gaps=True`` skips both checks).

    ``steps.csv``, ``eval.csv`` and ``config.toml`` are first checked against the digests the run sealed
    into ``summary.json`` or, for a run without a summary, against ``checkpoint_record(path)`` (what its
    last checkpoint recorded; the caller reads it, with torch). A file that differs raises
    :class:`~runlog.manifest.EditedRunError` unless ``allow_edited``; the run's :attr:`Run.verified_by`
    and :attr:`Run.warnings` say what was checked and what was not.

    Raises:
        FileNotFoundError: the directory, its ``config.toml`` or its ``steps.csv`` does not exist.
        ValueError: a file is malformed, edited, a required column is missing, or a value is out of range.
    """
    path = Path(path)
    if not path.is_dir():
        raise FileNotFoundError(f"run directory {path} does not exist")
    steps_path = path / "steps.csv"
    if not steps_path.is_file():
        raise FileNotFoundError(f"run directory {path} has no step log steps.csv")
    summary = read_summary(path / "summary.json")
    checked = verify_logs(path, summary=summary, record=checkpoint_record, allow_edited=allow_edited)
    config = _read_config(path)
    steps = validate_steps(_read_csv(steps_path), required=STEP_COLUMNS, source=str(steps_path),
                           contiguous=not allow_gaps)

    evals = None
    eval_path = path / "eval.csv"
    if eval_path.is_file():
        evals = _read_csv(eval_path)
        missing = [c for c in EVAL_COLUMNS if c not in evals.columns]
        if missing:
            raise ValueError(f"{eval_path}: missing column(s) {', '.join(missing)}")
        evals = numeric_columns(evals, [*EVAL_COLUMNS, "q_behavior", "q_novice"], str(eval_path))
        evals = evals.sort_values("step", kind="stable").reset_index(drop=True)

    summary_path = path / "summary.json"
    if summary is not None:
        total = summary.get("total_steps")
        if not allow_gaps and isinstance(total, int) and total != len(steps):
            raise ValueError(f"{steps_path} holds {len(steps)} rows but the run took {total} steps "
                             f"({summary_path}); allow_gaps=True to analyse it anyway")
    return Run(path=path, config=config, steps=steps, eval=evals, summary=summary, verified_by=checked.source,
               warnings=checked.warnings)


def test_rows(evals: pd.DataFrame) -> pd.DataFrame:
    """The test-split rows of an ``eval.csv`` (all rows of a log written before it had a ``split`` column)."""
    return evals[evals["split"] == "test"] if "split" in evals.columns else evals


def as_run(run: Run | str | os.PathLike[str]) -> Run:
    """``run`` itself if it is a :class:`Run`, else :func:`load_run` of it."""
    return run if isinstance(run, Run) else load_run(run)


def json_safe(obj: Any) -> Any:
    """Recursively turn numpy scalars into Python ones and NaN/inf into None (strict JSON)."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, Path):
        return str(obj)
    return obj


__all__ = ["DEFAULT_GAMMA", "EVAL_COLUMNS", "STEP_COLUMNS", "BOUND_COLUMNS", "EditedRunError", "Run", "as_run",
           "check_gamma", "drop_incomplete_last", "json_safe", "last_episode_complete", "load_run",
           "numeric_columns", "test_rows", "validate_steps"]
