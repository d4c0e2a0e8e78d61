"""Load a run directory and validate its per-step log.

A run directory (written by the training loop, or by hand) holds:

* ``config.toml``  -- required; top-level ``task``, ``algo``, ``steps``, ``seed``; tables ``[human]``
  (``kind``, ``epsilon``, ``kappa``, ``delay``, ``release_after``, ``profile``) and ``[learner]``
  (``gamma``, default 0.99, and other hyper-parameters);
* ``steps.csv``    -- required; one row per environment step (see :data:`STEP_COLUMNS`);
* ``eval.csv``     -- optional; one row per evaluation;
* ``summary.json`` -- optional.

Nothing here imports torch or :mod:`pvp_hitl`: a log from any learner, or a hand-made
:class:`pandas.DataFrame`, goes through :func:`validate_steps` and the rest of :mod:`analysis`.
"""

from __future__ import annotations

import json
import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from runlog.schema import BASE_COLUMNS, BOUND_COLUMNS

#: Columns every ``steps.csv`` of a run directory must have (the action columns are not checked).
STEP_COLUMNS: tuple[str, ...] = BASE_COLUMNS
_INDICATORS: tuple[str, ...] = (*BOUND_COLUMNS, "takeover_start", "terminated", "truncated", "success")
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
    """

    path: Path
    config: dict[str, Any]
    steps: pd.DataFrame
    eval: pd.DataFrame | None = None
    summary: dict[str, Any] | None = None
    name: str = field(default="")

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


def check_probability(value: Any, name: str) -> float:
    """Return ``value`` as a float, or raise ValueError unless 0 <= value <= 1."""
    try:
        p = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number in [0, 1], got {value!r}") from None
    if isinstance(value, bool) or not (0.0 <= p <= 1.0):
        raise ValueError(f"{name} must be in [0, 1], got {value!r}")
    return p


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
            check_probability(human[key], f"{where}: human.{key}")
    for key in ("delay", "release_after"):
        if key in human:
            v = human[key]
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ValueError(f"{where}: human.{key} must be an integer >= 0, got {v!r}")
    if "kind" in human and human["kind"] not in ("simulated", "keyboard", "gamepad"):
        raise ValueError(
            f"{where}: human.kind must be 'simulated', 'keyboard' or 'gamepad', got {human['kind']!r}"
        )
    if "gamma" in learner:
        check_gamma(learner["gamma"], source=f"{where}: learner.gamma")


def validate_steps(steps: pd.DataFrame, *, required: tuple[str, ...] = BOUND_COLUMNS,
                   source: str = "steps", contiguous: bool = False) -> pd.DataFrame:
    """Check a per-step log and return a clean copy (sorted by ``step`` when present).

    Checks, each raising ValueError that names the column and ``source``:

    * the columns ``episode``, ``t`` and ``required`` exist and hold no missing values;
    * every indicator column present holds only 0/1;
    * the rows of each episode are contiguous and ``t`` runs 0, 1, 2, ... inside it;
    * ``terminated``/``truncated`` (when present) are set only on an episode's last row;
    * ``violation_behavior = (1 - intervene) * violation_novice + intervene * violation_human``;
    * with ``contiguous`` (a run's own log): ``step`` runs 0, 1, ..., N − 1 and ``episode`` 0, 1, ...
      with no gap, so a log missing steps or episodes is refused.
    """
    if not isinstance(steps, pd.DataFrame):
        raise TypeError(f"{source}: expected a pandas DataFrame, got {type(steps).__name__}")
    needed = ["episode", "t", *[c for c in required if c not in ("episode", "t")]]
    missing = [c for c in needed if c not in steps.columns]
    if missing:
        raise ValueError(f"{source}: missing column(s) {', '.join(missing)}")
    if len(steps) == 0:
        raise ValueError(f"{source}: the step log is empty")
    df = steps.copy()
    if "step" in df.columns:
        if df["step"].isna().any():
            raise ValueError(f"{source}: column step has missing values")
        df = df.sort_values("step", kind="stable").reset_index(drop=True)
        if df["step"].duplicated().any():
            raise ValueError(f"{source}: column step has duplicate values")
    else:
        df = df.reset_index(drop=True)
    for col in ("episode", "t", *[c for c in _INDICATORS if c in df.columns]):
        values = df[col]
        if values.isna().any():
            first = int(values.isna().to_numpy().argmax())
            raise ValueError(f"{source}: column {col} has missing values (first at row {first})")
        arr = np.asarray(values, dtype=float)
        if not np.all(arr == np.round(arr)):
            raise ValueError(f"{source}: column {col} must hold integers")
        df[col] = arr.astype(np.int64)
        if col in _INDICATORS and not np.isin(df[col].to_numpy(), (0, 1)).all():
            bad = df[col][~df[col].isin((0, 1))].iloc[0]
            raise ValueError(f"{source}: column {col} must hold only 0/1, found {bad}")

    ep = df["episode"].to_numpy()
    t = df["t"].to_numpy()
    if contiguous:
        _check_contiguous(df, source)
    starts = np.r_[True, ep[1:] != ep[:-1]]
    if len(np.unique(ep)) != int(starts.sum()):
        raise ValueError(f"{source}: the rows of each episode must be contiguous (column episode)")
    # expected in-episode index: position since the episode's first row
    run_id = np.cumsum(starts) - 1
    first_row = np.flatnonzero(starts)
    expected_t = np.arange(len(df)) - first_row[run_id]
    if not np.array_equal(t, expected_t):
        row = int(np.flatnonzero(t != expected_t)[0])
        raise ValueError(
            f"{source}: column t must count 0, 1, 2, ... inside each episode; "
            f"row {row} (episode {ep[row]}) has t={t[row]}, expected {expected_t[row]}"
        )
    last_of_episode = np.r_[ep[1:] != ep[:-1], True]
    for col in ("terminated", "truncated"):
        if col in df.columns:
            early = (df[col].to_numpy() == 1) & ~last_of_episode
            if early.any():
                row = int(np.flatnonzero(early)[0])
                raise ValueError(
                    f"{source}: column {col} is set at row {row} (episode {ep[row]}, t={t[row]}), "
                    "which is not the last row of its episode"
                )
    if all(c in df.columns for c in BOUND_COLUMNS):
        i = df["intervene"].to_numpy()
        c = (1 - i) * df["violation_novice"].to_numpy() + i * df["violation_human"].to_numpy()
        bad = c != df["violation_behavior"].to_numpy()
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            raise ValueError(
                f"{source}: violation_behavior != (1-intervene)*violation_novice + intervene*violation_human "
                f"on {int(bad.sum())} row(s), first at row {row}"
            )
    return df


def last_episode_complete(steps: pd.DataFrame) -> bool:
    """True if the log's last row ends an episode (terminated or truncated).

    A log without ``terminated``/``truncated`` columns is taken to end on an episode boundary.
    """
    if "terminated" not in steps.columns and "truncated" not in steps.columns:
        return True
    last = steps.iloc[-1]
    return bool(last.get("terminated", 0) or last.get("truncated", 0))


def drop_incomplete_last(steps: pd.DataFrame) -> tuple[pd.DataFrame, bool]:
    """Drop the last episode if the run stopped inside it; returns ``(steps, dropped)``.

    A log that holds a single, incomplete episode is returned whole (nothing else would be left).
    """
    if last_episode_complete(steps):
        return steps, False
    last_ep = steps["episode"].iloc[-1]
    kept = steps[steps["episode"] != last_ep]
    if len(kept) == 0:
        return steps, False
    return kept.reset_index(drop=True), True


def _read_config(path: Path) -> dict[str, Any]:
    cfg_path = path / "config.toml"
    if not cfg_path.is_file():
        raise FileNotFoundError(f"run directory {path} has no config.toml")
    try:
        with cfg_path.open("rb") as fh:
            config = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{cfg_path}: not valid TOML ({exc})") from None
    _check_config(config, cfg_path)
    return config


def _read_csv(path: Path) -> pd.DataFrame:
    try:
        return pd.read_csv(path)
    except pd.errors.EmptyDataError:
        raise ValueError(f"{path}: the file is empty") from None


def _check_contiguous(df: pd.DataFrame, source: str) -> None:
    if "step" in df.columns:
        step = df["step"].to_numpy()
        gap = np.flatnonzero(step != np.arange(len(df)))
        if len(gap):
            raise ValueError(f"{source}: column step must run 0, 1, ..., {len(df) - 1} without gaps; row {gap[0]} "
                             f"holds step {step[gap[0]]} (a log cut or missing steps; allow_gaps=True to analyse it)")
    episodes = pd.unique(df["episode"])
    if not np.array_equal(episodes, np.arange(len(episodes))):
        first = int(np.flatnonzero(episodes != np.arange(len(episodes)))[0])
        raise ValueError(f"{source}: episodes must be numbered 0, 1, ... without gaps; episode {episodes[first]} "
                         f"follows {episodes[first - 1] if first else 'nothing'} (allow_gaps=True to analyse it)")


def load_run(path: str | os.PathLike[str], *, allow_gaps: bool = False) -> Run:
    """Load and validate the run directory ``path``; its step log must hold steps 0…N−1 and, when the
    run finished, ``summary.json``'s ``total_steps`` rows (``allow_gaps=True`` skips both checks).

    Raises:
        FileNotFoundError: the directory, its ``config.toml`` or its ``steps.csv`` does not exist.
        ValueError: a file is malformed, a required column is missing, or a value is out of range.
    """
    path = Path(path)
    if not path.is_dir():
        raise FileNotFoundError(f"run directory {path} does not exist")
    steps_path = path / "steps.csv"
    if not steps_path.is_file():
        raise FileNotFoundError(f"run directory {path} has no step log steps.csv")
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
        evals = evals.sort_values("step", kind="stable").reset_index(drop=True)

    summary = None
    summary_path = path / "summary.json"
    if summary_path.is_file():
        try:
            summary = json.loads(summary_path.read_text())
        except json.JSONDecodeError as exc:
            raise ValueError(f"{summary_path}: not valid JSON ({exc})") from None
        if not isinstance(summary, dict):
            raise ValueError(f"{summary_path}: expected a JSON object")
        total = summary.get("total_steps")
        if not allow_gaps and isinstance(total, int) and total != len(steps):
            raise ValueError(f"{steps_path} holds {len(steps)} rows but the run took {total} steps "
                             f"({summary_path}); allow_gaps=True to analyse it anyway")
    return Run(path=path, config=config, steps=steps, eval=evals, summary=summary)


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
