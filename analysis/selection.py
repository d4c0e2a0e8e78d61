"""A hyper-parameter chosen on validation and scored on test (docs/design.md, "Reading the study across humans").

A run's evaluation selected on validation (``summary.json``'s ``best_eval``) carries two scores: its validation
success (``best_eval.val``), which chose it, and its test success, which is reported. One level up, the same
protocol chooses a hyper-parameter: among the values of ``axis`` tried in a configuration, the one whose runs have
the highest mean validation success over seeds, scored by its runs' test success. The choice never sees the test
scenes; it does use the same training seeds, as the checkpoint selection does.

:func:`choose_on_validation` compares the values on common seeds: those of a ``preferred`` value where one is
given (a study's own value: a value without a run at each of them is not eligible, and a tie keeps the preferred
one; a group where the preferred value itself is not eligible is left out), else the seeds every value has (a tie
keeps the first value in sorted order). A value with a run that has no validation score (no evaluation) is not
eligible.

:func:`held_out_scores` removes the shared seeds: each compared seed is scored at the value chosen on the
*other* seeds (leave one seed out), so no seed's score took part in choosing its value.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import pandas as pd

CHOICE_COLUMNS = ("chosen", "preferred", "validation", "seeds")


def _sort_key(value: Any) -> tuple[int, Any]:
    return (1, str(value)) if isinstance(value, str) else (0, value)


def choose_on_validation(runs: pd.DataFrame, by: Sequence[str], axis: str, *, val: str = "val", seed: str = "seed",
                         preferred: Callable[[pd.DataFrame], Any] | None = None) -> pd.DataFrame:
    """Per group of ``by`` in ``runs`` (one row per run): the value of ``axis`` chosen on validation.

    Columns: ``by``, ``chosen``, ``preferred`` (``preferred(group)``, or None), ``validation`` (each eligible
    value's mean ``val`` over the compared seeds, a dict in sorted order) and ``seeds`` (the compared seeds, a
    sorted list). A group with no eligible value, or whose preferred value is not eligible, is left out."""
    missing = [c for c in (*by, axis, val, seed) if c not in runs.columns]
    if missing:
        raise ValueError(f"choose_on_validation: no column {missing[0]!r} in the runs (columns: "
                         f"{', '.join(map(str, runs.columns))})")
    rows = []
    groups = runs.groupby(list(by), sort=False, dropna=False) if by else [((), runs)]
    for key, g in groups:
        key = key if isinstance(key, tuple) else (key,)
        values = sorted(g[axis].drop_duplicates(), key=_sort_key)
        pick = preferred(g) if preferred is not None else None
        if pick is not None:
            seeds = set(g.loc[g[axis] == pick, seed])
        else:
            seeds = set.intersection(*(set(g.loc[g[axis] == v, seed]) for v in values)) if values else set()
        scores: dict[Any, float] = {}
        for v in values:
            at = g[(g[axis] == v) & g[seed].isin(seeds)].drop_duplicates(seed)
            if seeds and len(at) == len(seeds) and at[val].notna().all():
                scores[v] = float(at[val].mean())
        if not scores or (pick is not None and pick not in scores):
            continue  # nothing to compare, or nothing to compare with
        top = max(scores.values())
        chosen = pick if pick is not None and scores[pick] >= top else next(v for v in scores if scores[v] == top)
        rows.append({**dict(zip(by, key, strict=True)), "chosen": chosen, "preferred": pick, "validation": scores,
                     "seeds": sorted(seeds)})
    return pd.DataFrame(rows, columns=[*by, *CHOICE_COLUMNS])


def _compared(runs: pd.DataFrame, choice: pd.Series, by: Sequence[str], seed: str) -> pd.DataFrame:
    """The runs of ``choice``'s group (its ``by`` values) on its compared seeds."""
    mask = runs[seed].isin(choice["seeds"])
    for k in by:
        mask &= runs[k] == choice[k]
    return runs[mask]


def runs_at(runs: pd.DataFrame, choice: pd.Series, by: Sequence[str], axis: str, value: Any,
            seed: str = "seed") -> pd.DataFrame:
    """The runs of ``choice``'s group (its ``by`` values) at ``value`` of ``axis`` on its compared seeds, one per
    seed."""
    group = _compared(runs, choice, by, seed)
    return group[group[axis] == value].drop_duplicates(seed)


def scores_at(runs: pd.DataFrame, choice: pd.Series, by: Sequence[str], axis: str, value: Any, score: str,
              seed: str = "seed") -> list[float]:
    """The per-seed ``score`` of :func:`runs_at`, in the order of the compared seeds (NaN where a seed has no
    run)."""
    at = runs_at(runs, choice, by, axis, value, seed).set_index(seed)[score]
    return [float(at[s]) if s in at.index else math.nan for s in choice["seeds"]]


def held_out_scores(runs: pd.DataFrame, choice: pd.Series, by: Sequence[str], axis: str, score: str, *,
                    val: str = "val", seed: str = "seed",
                    preferred: Callable[[pd.DataFrame], Any] | None = None) -> list[tuple[Any, float]]:
    """Leave one seed out: per compared seed of ``choice`` (a row of :func:`choose_on_validation`, in its seed
    order), the value :func:`choose_on_validation` chooses over the *other* compared seeds, among ``choice``'s
    eligible values and by the same rule (``preferred`` as given there), and this seed's ``score`` at it:
    ``(value, score)``. With one compared seed there is nothing to choose on: ``(None, NaN)``."""
    group = _compared(runs, choice, by, seed)
    group = group[group[axis].isin(list(choice["validation"]))]
    out: list[tuple[Any, float]] = []
    for s in choice["seeds"]:
        rest = choose_on_validation(group[group[seed] != s], by, axis, val=val, seed=seed, preferred=preferred)
        if rest.empty:
            out.append((None, math.nan))
            continue
        value = rest.iloc[0]["chosen"]
        at = group[(group[axis] == value) & (group[seed] == s)]
        out.append((value, float(at[score].iloc[0])))
    return out


__all__ = ["CHOICE_COLUMNS", "choose_on_validation", "held_out_scores", "runs_at", "scores_at"]
