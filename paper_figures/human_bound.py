"""The bound of appendix D on the imperfect-human study's PVP runs (issue #31, :mod:`paper_figures.human_sweep`).

Per run, the tight verdict of :func:`analysis.bound.check` on its ``steps.csv``, else on its committed
``bound.json``, else "not checked" (never invented); with it the human as the run's log measured it: the joint
miss rate κ̂ and the in-control error rate ε̂ (the ``effective`` block of the report). A behaviour the theorem has
no parameter for shows there as what it does to the takeovers: Gaussian action noise, for instance, as an ε̂
well above the declared ε = 0, because the oracle labels each noisy action.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pandas as pd

from paper_figures import _common as c
from paper_figures.human_settings import setting_order

COLUMNS = ["task", "steps", "human", "PVP runs", "bound verdicts", "κ̂ (measured)", "ε̂ (measured)", "source"]


def _estimate(effective: dict[str, Any], key: str) -> float:
    """A point estimate of the report's ``effective`` block (a ``{"value": ...}`` dict), NaN where absent."""
    value = (effective.get(key) or {}).get("value")
    return float(value) if isinstance(value, int | float) else math.nan


def bound_verdict(d: Path) -> tuple[str, str, dict[str, float]]:
    """The bound's tight verdict on the PVP run directory ``d``, where it comes from, and the measured human
    (``kappa_hat``, ``epsilon_hat``; NaN where the source has none)."""
    from analysis.bound import check

    if (d / "steps.csv").exists():
        try:
            rep = check(d, n_resamples=200)  # the resamples size the estimates' intervals only, no verdict
        except (OSError, ValueError, TypeError, KeyError) as err:
            return "not checked", f"check failed: {str(err).splitlines()[0] if str(err) else type(err).__name__}", {}
        report = rep.to_dict()
        source = "analysis.bound.check on steps.csv"
    elif (d / "bound.json").exists():
        report = json.loads((d / "bound.json").read_text())
        source = "committed bound.json"
    else:
        return "not checked", "only the committed small files (no steps.csv, no bound.json)", {}
    effective = report.get("effective") or {}
    human = {"kappa_hat": _estimate(effective, "kappa_hat"), "epsilon_hat": _estimate(effective, "epsilon_eff")}
    tight = report.get("tight") or {}
    if not tight.get("verdict"):
        return "not checked", f"{source} without a tight verdict (no κ and ε to test: a person's run)", human
    by = tight.get("attributed_to")
    return tight["verdict"] + (f" ({by})" if tight["verdict"] == "violated" and by else ""), source, human


def _mean(values: pd.Series) -> str:
    """The mean over runs of the finite values with its interval (as the study's cells), or "–"."""
    finite = values[pd.notna(values)].astype(float)
    return c.fmt_ci(*c.bootstrap_ci(finite)) if len(finite) else "–"


def bound_table(runs: pd.DataFrame, pvp: str = "pvp") -> pd.DataFrame:
    """Per task, budget and human setting, the count of each bound verdict over PVP's runs and the measured
    human (mean over the runs, with its interval). ``runs`` has the columns ``bound``, ``bound_source``,
    ``kappa_hat`` and ``epsilon_hat`` that :func:`bound_verdict` gives."""
    rows = []
    for (task, steps), g in runs[runs.algo == pvp].groupby(["task", "steps"], sort=False):
        for human in setting_order(g):
            h = g[g.human == human]
            counts = h["bound"].value_counts()
            rows.append({"task": task, "steps": steps, "human": human, "PVP runs": len(h),
                         "bound verdicts": ", ".join(f"{v} {n}" for v, n in counts.items()),
                         "κ̂ (measured)": _mean(h["kappa_hat"]), "ε̂ (measured)": _mean(h["epsilon_hat"]),
                         "source": "; ".join(sorted(set(h["bound_source"])))})
    return pd.DataFrame(rows, columns=COLUMNS)


__all__ = ["bound_table", "bound_verdict"]
