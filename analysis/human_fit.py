"""Estimators of a simulated human's parameters from its step log (``steps.csv``), with intervals.

What each one reads (``I`` = intervene, ``Cn``/``Ch`` = C(s, a_n)/C(s, a_h), g = the log's ``step``, x = g/(N − 1)
over a log of N steps; docs/design.md, "The human model"):

* :func:`miss_rate` — κ̂ = P(I = 0 | Cn = 1) with a Wilson interval at the effective size of a lag-one
  autocorrelated series, n (1 − λ̂)/(1 + λ̂) (λ̂ from :func:`lapse_length`'s transitions; 0 for i.i.d. misses).
* :func:`lapse_length` — L̂ = 1/(1 − P̂(miss at g + 1 | miss at g)) over pairs of consecutive violating steps
  (at delay 0 a violating step is missed iff the human is lapsed); Clopper-Pearson interval, mapped. For
  i.i.d. misses L̂ estimates 1/(1 − κ), the mean run of i.i.d. misses.
* :func:`ramp` — a linear ramp start + (end − start)·x of an indicator by least squares, with normal
  intervals from the cluster-robust covariance over contiguous blocks of the run: κ's fatigue on the violating steps
  (y = miss), ε's on the steps in control (y = Ch), the delay's on :func:`delays`.
* :func:`delays` — each takeover's delay (κ = 0): takeover start − the violating step that triggered it.
* :func:`noise_sigma` — σ̂ of Gaussian action noise around a reference action (``action_novice`` when the
  novice is the expert): the censored-normal (Tobit) maximum likelihood, actions at the bounds counted as
  clipped; likelihood-ratio interval.
* :func:`density_threshold` — the interval of thresholds of the density rule that reproduce every decision
  of a log (κ = 0, a deterministic expert with declared std σ, no action noise: a_h is the expert's action).
* :func:`braking` — how many of the human's actions brake (throttle < 0): 0 for a ``no_brake`` human.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy import optimize, stats

from analysis.intervals import Estimate, check_confidence, clopper_pearson, wilson


def _misses(steps: pd.DataFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per row: Cn = 1, miss (I = 0 and Cn = 1), and whether the next row is the next step."""
    df = steps.sort_values("step", kind="stable") if "step" in steps else steps
    viol = df["violation_novice"].to_numpy() == 1
    miss = viol & (df["intervene"].to_numpy() == 0)
    step = df["step"].to_numpy() if "step" in df else np.arange(len(df))
    return viol, miss, np.r_[np.diff(step) == 1, False]


def transitions(steps: pd.DataFrame) -> tuple[int, int, int, int]:
    """``(n_stay, n_from_miss, n_enter, n_from_notice)`` over consecutive pairs of violating steps."""
    viol, miss, next_ok = _misses(steps)
    pair = viol & np.r_[viol[1:], False] & next_ok
    nxt = np.r_[miss[1:], False]
    from_miss, from_notice = pair & miss, pair & ~miss
    return int((from_miss & nxt).sum()), int(from_miss.sum()), int((from_notice & nxt).sum()), int(from_notice.sum())


def lapse_length(steps: pd.DataFrame, confidence: float = 0.99) -> Estimate:
    """L̂ (module docstring); NaN without a missed violating step followed by another violating step."""
    n_stay, n_from, _, _ = transitions(steps)
    if n_from == 0:
        return Estimate.nan()
    low, high = clopper_pearson(n_stay, n_from, check_confidence(confidence))
    def to_length(p: float) -> float:
        return math.inf if p >= 1 else 1.0 / (1.0 - p)

    return Estimate(to_length(n_stay / n_from), to_length(low), to_length(high))


def miss_rate(steps: pd.DataFrame, confidence: float = 0.99) -> Estimate:
    """κ̂ = P(I = 0 | Cn = 1) with the autocorrelation-corrected interval (module docstring)."""
    viol, miss, _ = _misses(steps)
    n = int(viol.sum())
    if n == 0:
        return Estimate.nan()
    k = float(miss[viol].mean())
    n_stay, n_from, n_enter, n_notice = transitions(steps)
    lam = (n_stay / n_from if n_from else 0.0) - (n_enter / n_notice if n_notice else 0.0)
    lam = min(max(lam, 0.0), 0.99)
    low, high = wilson(k, n * (1 - lam) / (1 + lam), check_confidence(confidence))
    return Estimate(k, min(low, k), max(high, k))


BLOCKS = 40  # ramp: the rows fall into this many contiguous blocks of x, the clusters of its covariance


def _ols(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Coefficients (the values at x = 0 and x = 1) and their cluster-robust covariance, clusters the
    :data:`BLOCKS` contiguous blocks of x (rows near in time are dependent: lapses, takeovers); None if x is
    constant."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if len(x) < 3 or np.ptp(x) == 0:
        return None
    design = np.column_stack([1 - x, x])
    coef, *_ = np.linalg.lstsq(design, y, rcond=None)
    scores = design * (y - design @ coef)[:, None]
    cluster = np.minimum((x - x.min()) / np.ptp(x) * BLOCKS, BLOCKS - 1).astype(int)
    meat = np.zeros((2, 2))
    for c in np.unique(cluster):
        v = scores[cluster == c].sum(axis=0)
        meat += np.outer(v, v)
    bread = np.linalg.inv(design.T @ design)
    return coef, bread @ meat @ bread


def _normal(value: float, var: float, confidence: float) -> Estimate:
    half = float(stats.norm.ppf(1 - (1 - check_confidence(confidence)) / 2)) * math.sqrt(max(var, 0.0))
    return Estimate(float(value), float(value - half), float(value + half))


def ramp(x: np.ndarray, y: np.ndarray, confidence: float = 0.99) -> tuple[Estimate, Estimate]:
    """``(start, end)`` of the least-squares line y ≈ start + (end − start)·x, normal intervals."""
    fit = _ols(x, y)
    if fit is None:
        return Estimate.nan(), Estimate.nan()
    coef, cov = fit
    return _normal(coef[0], cov[0, 0], confidence), _normal(coef[1], cov[1, 1], confidence)


def ramp_change(x: np.ndarray, y: np.ndarray, confidence: float = 0.99) -> Estimate:
    """end − start of :func:`ramp`, with its interval (0 inside it: no evidence of a ramp)."""
    fit = _ols(x, y)
    if fit is None:
        return Estimate.nan()
    coef, cov = fit
    return _normal(coef[1] - coef[0], cov[0, 0] + cov[1, 1] - 2 * cov[0, 1], confidence)


def progress(steps: pd.DataFrame, horizon: int | None = None) -> np.ndarray:
    """x = step / (horizon − 1) of every row (``horizon``: the run's steps; default the log's)."""
    step = steps["step"].to_numpy(dtype=float)
    horizon = len(steps) if horizon is None else horizon
    return step / max(horizon - 1, 1)


def delays(steps: pd.DataFrame) -> pd.DataFrame:
    """One row per takeover whose trigger is in the log: ``step`` (the triggering violation) and ``delay``.

    Assumes κ = 0: out of control, the first violating proposal is noticed; a takeover ends only by a
    release (on an acceptable proposal). A trigger whose takeover the episode's end cut is left out.
    """
    out: list[tuple[int, int]] = []
    for _, ep in steps.groupby("episode", sort=False):
        mode, start = "free", 0
        for g, i, cn in zip(ep["step"].to_numpy(), ep["intervene"].to_numpy(), ep["violation_novice"].to_numpy(),
                            strict=True):
            if mode == "control":
                mode = "control" if i else "free"
            elif mode == "pending":
                if i:
                    out.append((start, int(g - start)))
                    mode = "control"
            elif cn:
                if i:
                    out.append((int(g), 0))
                    mode = "control"
                else:
                    mode, start = "pending", int(g)
    return pd.DataFrame(out, columns=["step", "delay"])


def _action(steps: pd.DataFrame, name: str) -> np.ndarray:
    cols = sorted((c for c in steps.columns if c.startswith(f"{name}_")), key=lambda c: int(c.rsplit("_", 1)[1]))
    if not cols:
        raise ValueError(f"the log has no {name}_k columns (a discrete task has no continuous actions)")
    return steps[cols].to_numpy(dtype=float)


def noise_sigma(steps: pd.DataFrame, reference: str = "action_novice", *, low: float = -1.0, high: float = 1.0,
                confidence: float = 0.99) -> Estimate:
    """σ̂ of a_h = clip(reference + σ z, low, high) over every axis of every row (module docstring)."""
    mu, a = _action(steps, reference).ravel(), _action(steps, "action_human").ravel()
    at_high, at_low = a >= high, a <= low
    free = ~(at_high | at_low)
    r = (a - mu)[free]

    def loglik(log_s: float) -> float:
        s = math.exp(log_s)
        return float(np.sum(-log_s - 0.5 * (r / s) ** 2) + stats.norm.logsf((high - mu[at_high]) / s).sum()
                     + stats.norm.logcdf((low - mu[at_low]) / s).sum())

    if r.size < 2:
        return Estimate.nan()
    guess = math.log(max(float(np.std(r)), 1e-6))
    best = optimize.minimize_scalar(lambda v: -loglik(v), bracket=(guess - 1, guess + 1))
    top, cut = -best.fun, float(stats.chi2.ppf(check_confidence(confidence), 1)) / 2
    def gap(v: float) -> float:
        return top - loglik(v) - cut

    lo = optimize.brentq(gap, best.x - 10, best.x)
    hi = optimize.brentq(gap, best.x, best.x + 10)
    return Estimate(math.exp(best.x), math.exp(lo), math.exp(hi))


def density_threshold(steps: pd.DataFrame, sigma: float) -> tuple[float, float]:
    """``(low, high)``: the density rule with a threshold in (low, high] takes over at exactly the log's
    takeover steps (low ≥ high: no threshold does). Reads a_h as the expert's mean, std ``sigma``."""
    z = (_action(steps, "action_novice") - _action(steps, "action_human")) / sigma
    dim = z.shape[1]
    density = np.exp(-0.5 * (z**2).sum(axis=1)) / (2 * math.pi * sigma**2) ** (dim / 2)
    took = steps["intervene"].to_numpy() == 1
    low = float(density[took].max()) if took.any() else 0.0
    high = float(density[~took].min()) if (~took).any() else math.inf
    return low, high


def braking(steps: pd.DataFrame, axis: int) -> tuple[int, int]:
    """``(braking, total)``: the human's actions with a negative component ``axis`` (throttle), of all."""
    throttle = _action(steps, "action_human")[:, axis]
    return int((throttle < 0).sum()), int(throttle.size)
