"""Validation of a per-step log (``steps.csv`` or a hand-made DataFrame): the rules every analysis relies on.

:func:`validate_steps` checks the columns, indicators, episode structure and the behaviour label;
:func:`drop_incomplete_last` removes an episode the log's end cut. No torch, no pvp_hitl.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from runlog.schema import BASE_COLUMNS, BOUND_COLUMNS

_INDICATORS: tuple[str, ...] = (*BOUND_COLUMNS, "takeover_start", "terminated", "truncated", "success")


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


def _numeric(steps: pd.DataFrame, source: str) -> pd.DataFrame:
    """A copy with the log's columns as numbers; ValueError naming the column and row of a cell that is not
    one, or of a reward or cost that is NaN or infinite (it would be dropped from every sum)."""
    df = steps.copy()
    for col in [c for c in df.columns if c in BASE_COLUMNS or str(c).startswith("action_")]:
        if not pd.api.types.is_numeric_dtype(df[col]):
            values = pd.to_numeric(df[col], errors="coerce")
            bad = (values.isna() & df[col].notna()).to_numpy()
            if bad.any():
                row = int(np.flatnonzero(bad)[0])
                raise ValueError(f"{source}: column {col}, row {row}: {df[col].iloc[row]!r} is not a number")
            df[col] = values
    for col in ("reward", "cost"):
        if col in df.columns:
            bad = ~np.isfinite(df[col].to_numpy(dtype=float))
            if bad.any():
                row = int(np.flatnonzero(bad)[0])
                raise ValueError(f"{source}: column {col} holds {df[col].iloc[row]} at row {row} ({int(bad.sum())} "
                                 "row(s) in all); a cost or reward that is not a finite number cannot be summed")
    return df


def validate_steps(steps: pd.DataFrame, *, required: tuple[str, ...] = BOUND_COLUMNS,
                   source: str = "steps", contiguous: bool = False) -> pd.DataFrame:
    """Check a per-step log and return a clean copy (sorted by ``step`` when present).

    Checks, each raising ValueError that names the column and ``source``:

    * the columns ``episode``, ``t`` and ``required`` exist and hold no missing values;
    * every column of the log's layout holds numbers (the first that does not is named with its row), and
      ``reward`` and ``cost`` finite ones (a NaN would drop out of every sum);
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
    df = _numeric(steps, source)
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


def drop_cut_episodes(steps: pd.DataFrame) -> tuple[pd.DataFrame, list[int]]:
    """Drop every episode before the log's last one that does not end with ``terminated`` or ``truncated``:
    an episode a stop cut, which the resumed run abandoned (docs/design.md, "Stopping a run"). Returns
    ``(steps, their numbers)``. The last episode is :func:`drop_incomplete_last`'s; a log without the
    columns is returned whole."""
    if "terminated" not in steps.columns and "truncated" not in steps.columns:
        return steps, []
    last = steps.groupby("episode", sort=False).tail(1).iloc[:-1]  # each episode's last row, but the log's last
    ends = last.reindex(columns=["terminated", "truncated"], fill_value=0).astype(bool).any(axis=1)
    cut = [int(e) for e in last.loc[~ends, "episode"]]
    if not cut:
        return steps, []
    return steps[~steps["episode"].isin(cut)].reset_index(drop=True), cut
