"""Intervals of a proportion and of bootstrap samples, knowing nothing of a step log.

:class:`Estimate` is a point value with its two-sided interval; :func:`percentile_interval` reads one off
bootstrap replicates; :func:`clopper_pearson` and :func:`wilson` are the binomial intervals of a rate,
:func:`weighted_rate_interval` picks between them for a weighted 0/1 indicator (Kish's effective size for
unequal weights). :mod:`analysis.estimators` applies them to a run's log; :mod:`analysis.human_fit` and
:mod:`analysis.conditional` to a human's rates. All of them take fractional (effective) counts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats


def check_confidence(confidence: float) -> float:
    """``confidence`` as a float; a ValueError unless it lies in (0, 1)."""
    c = float(confidence)
    if not 0.0 < c < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    return c


@dataclass(frozen=True)
class Estimate:
    """A point value with a two-sided interval at the report's confidence level (NaN if undefined)."""

    value: float
    low: float
    high: float

    def to_dict(self) -> dict[str, float | None]:
        def f(x: float) -> float | None:
            return float(x) if np.isfinite(x) else None

        return {"value": f(self.value), "low": f(self.low), "high": f(self.high)}

    @classmethod
    def nan(cls) -> Estimate:
        return cls(np.nan, np.nan, np.nan)


def percentile_interval(samples: np.ndarray, value: float, confidence: float) -> Estimate:
    """Percentile interval of bootstrap ``samples`` (NaN resamples ignored), widened to contain ``value``."""
    confidence = check_confidence(confidence)
    value = float(value)
    samples = np.asarray(samples, dtype=float)
    samples = samples[np.isfinite(samples)]
    if not np.isfinite(value) or samples.size == 0:
        return Estimate(value, np.nan, np.nan)
    alpha = 1.0 - confidence
    low, high = np.quantile(samples, [alpha / 2, 1 - alpha / 2])
    return Estimate(value, float(min(low, value)), float(max(high, value)))


def clopper_pearson(k: float, n: float, confidence: float) -> tuple[float, float]:
    """Exact (Clopper-Pearson) binomial interval for ``k`` successes out of ``n``, two-sided at ``confidence``.

    Not ``scipy.stats.binomtest(k, n).proportion_ci(method="exact")``, which gives the same interval for
    integers (tested) but takes integers only: callers pass effective, fractional counts (issue 34, point 8)."""
    confidence = check_confidence(confidence)
    if n <= 0:
        return (np.nan, np.nan)
    alpha = 1.0 - confidence
    low = 0.0 if k <= 0 else float(stats.beta.ppf(alpha / 2, k, n - k + 1))
    high = 1.0 if k >= n else float(stats.beta.ppf(1 - alpha / 2, k + 1, n - k))
    return (low, high)


def wilson(p: float, n: float, confidence: float) -> tuple[float, float]:
    """Wilson score interval for a proportion ``p`` observed on ``n`` (possibly fractional) trials.

    Not ``binomtest(...).proportion_ci(method="wilson")``: that needs integer counts, and ``n`` here is
    Kish's effective sample size or a lag-one corrected count."""
    confidence = check_confidence(confidence)
    if n <= 0 or not np.isfinite(p):
        return (np.nan, np.nan)
    z = float(stats.norm.ppf(1 - (1 - confidence) / 2))
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, float(centre - half)), min(1.0, float(centre + half)))


def kish_ess(w: np.ndarray) -> float:
    """Kish's effective sample size ``(sum w)^2 / sum w^2`` (0 for no weight)."""
    w = np.asarray(w, dtype=float)
    s2 = float(np.sum(w * w))
    return float(np.sum(w)) ** 2 / s2 if s2 > 0 else 0.0


def weighted_rate_interval(x: np.ndarray, w: np.ndarray, confidence: float) -> Estimate:
    """Binomial interval of the weighted rate ``sum w x / sum w`` of a 0/1 indicator ``x``.

    Equal weights: Clopper-Pearson on the step counts. Unequal weights: Wilson at Kish's effective
    sample size. Both treat steps as independent trials (see the module docstring).
    """
    x = np.asarray(x, dtype=float)
    w = np.asarray(w, dtype=float)
    total = float(w.sum())
    if total <= 0:
        return Estimate.nan()
    p = float(np.sum(w * x) / total)
    if np.allclose(w, w[0]):
        low, high = clopper_pearson(float(np.sum(x)), float(x.size), confidence)
    else:
        low, high = wilson(p, kish_ess(w), confidence)
    return Estimate(p, min(low, p), max(high, p))
