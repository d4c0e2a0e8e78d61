"""Statistics over seeds: what ``pvp-hitl report`` and ``paper_figures`` say about the runs of one configuration.

One place for the across-seed numbers of every table and figure (issues 32 and 34):

* :func:`bootstrap_ci` -- a statistic (default the mean) and its 95 % percentile-bootstrap interval over the
  seeds, by ``scipy.stats.bootstrap`` (2000 resamples, seeded: the same values give the same interval);
* :func:`iqm` -- the interquartile mean (``scipy.stats.trim_mean`` at 25 %), the robust aggregate of
  Agarwal et al. (2021) that ``main_curves`` reports with its bootstrap interval;
* :func:`summary` -- n, mean, std (ddof 1) and the bootstrap interval of the mean, the columns of
  ``report.csv``;
* :func:`compare` -- better / worse / tied from two sets of seeds (disjoint intervals or not);
* :func:`fmt_ci` -- ``0.50 [0.30, 0.70]``, the cell text of every Markdown table;
* :func:`success_ci` -- the mean of per-seed success rates, each over a finite number of scenes, and a
  two-stage bootstrap interval that counts both the seeds and the scenes (MetaDrive's Table 1 study, issue 30).

With 2 or 3 seeds a percentile-bootstrap "95 %" interval is close to the range of the seeds: it describes
them, it does not promise coverage; :data:`INTERVAL` says so wherever a table states its interval.

The within-run intervals of :mod:`analysis.estimators` (an episode bootstrap of seven ratio statistics
that the bound's tests need as joint replicates, under both weightings from the same resamples) and of
:mod:`analysis.fit_human` (a block bootstrap of a time series) are not across seeds and stay there:
``scipy.stats.bootstrap`` returns one statistic's interval from iid resamples of the rows it is given.
``rliable`` was not used: it installs against our pins, but its dependency ``arch`` fails to import with
pandas 3 (``deprecate_kwarg`` signature), so it cannot run.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np
from scipy import stats

LEVEL = 0.95
RESAMPLES = 2000
INTERVAL = f"95 % percentile-bootstrap interval over seeds ({RESAMPLES} resamples; with 2-3 seeds about their range)"


def finite(values: Iterable[Any]) -> np.ndarray:
    """The finite values of ``values`` as floats (None, NaN and inf dropped)."""
    x = np.asarray([v for v in values if v is not None], dtype=float)
    return x[np.isfinite(x)]


def bootstrap_ci(values: Iterable[float], statistic: Callable[..., Any] = np.mean,
                 level: float = LEVEL) -> tuple[float, float, float]:
    """(statistic, low, high): the percentile-bootstrap interval of ``statistic`` over ``values`` (seeds).

    Non-finite values are dropped. With fewer than two values, or all equal, the interval is the point
    itself (one seed has no spread to resample); all three are NaN when there is no value."""
    x = finite(values)
    if len(x) == 0:
        return (float("nan"),) * 3
    point = float(statistic(x))
    if len(x) < 2 or np.ptp(x) == 0:
        return point, point, point
    res = stats.bootstrap((x,), statistic, confidence_level=level, n_resamples=RESAMPLES, method="percentile",
                          random_state=np.random.default_rng(0))
    return point, float(res.confidence_interval.low), float(res.confidence_interval.high)


def iqm(x: np.ndarray, axis: int = -1) -> np.ndarray:
    """Interquartile mean: the mean of the middle 50 % (``scipy.stats.trim_mean`` at 25 %)."""
    return stats.trim_mean(x, 0.25, axis=axis)


def summary(values: Iterable[float]) -> dict[str, float]:
    """``n``, ``mean``, ``std`` (ddof 1; NaN below two values) and ``low``/``high`` (:func:`bootstrap_ci` of
    the mean) of the finite ``values``."""
    x = finite(values)
    mean, low, high = bootstrap_ci(x)
    return {"n": float(len(x)), "mean": mean, "std": float(x.std(ddof=1)) if len(x) > 1 else float("nan"),
            "low": low, "high": high}


def fmt_ci(point: float, low: float, high: float, digits: int = 2, spec: str | None = None) -> str:
    """``0.50 [0.30, 0.70]``; a single value when the interval is the point; ``–`` for NaN.

    ``spec`` (a format spec such as ``".3g"``) replaces the fixed ``digits``."""
    if not np.isfinite(point):
        return "–"
    fmt = spec or f".{digits}f"
    p, lo, hi = (f"{v:{fmt}}" for v in (point, low, high))
    if lo == hi == p or not (np.isfinite(low) and np.isfinite(high)):
        return p
    return f"{p} [{lo}, {hi}]"


def compare(ours: Sequence[float], theirs: Sequence[float], higher_is_better: bool = True) -> str:
    """``"better"`` / ``"worse"`` when the bootstrap intervals of the two means are disjoint in that
    direction, ``"tied"`` when they overlap; with one seed on a side there is no interval, and the result is
    ``"higher (1 seed)"`` / ``"lower (1 seed)"`` / ``"equal (1 seed)"``; ``"n/a"`` without a finite value."""
    a, b = bootstrap_ci(ours), bootstrap_ci(theirs)
    if not (np.isfinite(a[0]) and np.isfinite(b[0])):
        return "n/a"
    if min(len(finite(ours)), len(finite(theirs))) < 2:
        return ("higher" if a[0] > b[0] else "lower" if a[0] < b[0] else "equal") + " (1 seed)"
    if a[1] > b[2]:
        return "better" if higher_is_better else "worse"
    if a[2] < b[1]:
        return "worse" if higher_is_better else "better"
    return "tied"


SUCCESS_INTERVAL = ("two-stage bootstrap (4000 resamples): the seeds resampled with replacement, then each resampled "
                    "seed's success drawn from the Jeffreys Beta(k + 1/2, m - k + 1/2) of its k successes in m test "
                    "scenes, widened to the observed mean where it excludes it (all or no scenes succeeded); it counts "
                    "both the seed-to-seed spread and the finite scenes (with one seed: the scenes only)")


def success_ci(rates: Sequence[float], episodes: Sequence[int], level: float = LEVEL,
               resamples: int = 4000) -> tuple[float, float, float]:
    """(mean, low, high) of per-seed success rates, each over ``episodes`` test scenes: the two-stage bootstrap
    of :data:`SUCCESS_INTERVAL` (fixed generator: the same rows give the same interval); NaN without a rate."""
    pairs = [(r, int(m)) for r, m in zip(rates, episodes, strict=True) if np.isfinite(r) and m > 0]
    if not pairs:
        return (float("nan"),) * 3
    r, m = (np.asarray(v, dtype=float) for v in zip(*pairs, strict=True))
    k = np.round(r * m)
    rng = np.random.default_rng(0)
    idx = rng.integers(0, len(r), size=(resamples, len(r)))
    draws = rng.beta(k[idx] + 0.5, m[idx] - k[idx] + 0.5).mean(axis=1)
    low, high = np.quantile(draws, [(1 - level) / 2, (1 + level) / 2])
    point = float(r.mean())
    # Jeffreys' interval does not reach 0 at k = 0 (nor 1 at k = m); as in its usual modification, widen it to
    # the observed mean there
    return point, min(float(low), point), max(float(high), point)


__all__ = ["INTERVAL", "LEVEL", "RESAMPLES", "SUCCESS_INTERVAL", "bootstrap_ci", "compare", "finite", "fmt_ci", "iqm",
           "success_ci", "summary"]
