"""Estimators of S, W, psi, kappa, epsilon and the effective miss rate from a per-step log.

Notation (docs/design.md, "The bound"): for step t of an episode (t counts from 0 inside the
episode) ``I`` = intervene, ``Cn`` = C(s, a_n), ``Ch`` = C(s, a_h), ``C`` = C(s, a) = (1-I) Cn + I Ch,
and a weight ``w_t`` that is

* ``"discounted"``: ``w_t = gamma**t`` -- the weighting of the theorem (appendix D);
* ``"uniform"``:    ``w_t = 1``        -- every logged step counts once.

Over the N episodes of a log, with sums over all steps of all episodes:

==============  =====================================  ======================================
``S``           (1/N) sum w C                          mean over episodes of sum_t w_t C_t
``W``           (1/N) sum w                            mean over episodes of sum_t w_t
``psi``         sum w I / sum w                        intervention rate
``kappa_hat``   sum w (1-I) Cn / sum w                 joint miss rate of Assumption D.2
``epsilon_hat`` sum w I Ch / sum w I                   human error rate while in control
``kappa_eff``   sum w (1-I) Cn / sum w Cn              P(I=0 | Cn=1), the effective miss rate
``rate``        sum w C / sum w = kappa_hat + eps*psi  the per-step violation rate
==============  =====================================  ======================================

Because C = (1-I) Cn + I Ch, ``S = W * (kappa_hat + epsilon_hat * psi)`` exactly, under either
weighting, on any log. ``epsilon_hat`` is NaN when nobody intervened (its term ``epsilon_hat*psi``
is then 0); ``kappa_eff`` is NaN when the novice never violated.

Intervals. Steps inside an episode are strongly dependent (a takeover lasts several steps), so the
default interval of every estimate is an **episode (cluster) bootstrap**: episodes resampled with
replacement (seeded), every statistic recomputed from the per-episode sums, percentile interval.
:func:`binomial_intervals` treats steps as independent (Clopper-Pearson, or Wilson at Kish's effective size
for discounted weights, :mod:`analysis.intervals`): too narrow when interventions come in runs; for comparison.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from analysis.intervals import (
    Estimate,
    check_confidence,
    clopper_pearson,
    kish_ess,
    percentile_interval,
    weighted_rate_interval,
    wilson,
)
from analysis.runs import check_gamma, validate_steps

# The intervals live in analysis.intervals; their names stay importable from here.
__all__ = ["QUANTITIES", "STATISTICS", "WEIGHTINGS", "EpisodeSums", "Estimate", "binomial_intervals",
           "bootstrap_ratios", "check_confidence", "check_weighting", "clopper_pearson", "episode_sums", "estimate",
           "kish_ess", "percentile_interval", "point_estimates", "ratios", "resample_counts", "step_weights",
           "weighted_rate_interval", "wilson"]

WEIGHTINGS: tuple[str, ...] = ("discounted", "uniform")
#: Per-episode sums kept for each weighting (columns of :attr:`EpisodeSums.table`).
QUANTITIES: tuple[str, ...] = ("w", "wC", "wI", "wMiss", "wICh", "wCn")
#: The statistics :func:`ratios` returns.
STATISTICS: tuple[str, ...] = ("S", "W", "psi", "kappa_hat", "epsilon_hat", "kappa_eff", "rate")


def check_weighting(weighting: str) -> str:
    if weighting not in WEIGHTINGS:
        raise ValueError(f"weighting must be one of {', '.join(WEIGHTINGS)}, got {weighting!r}")
    return weighting


def step_weights(t: np.ndarray, weighting: str, gamma: float) -> np.ndarray:
    """The weight of each step: ``gamma**t`` (discounted) or 1 (uniform); ``t`` is the in-episode index."""
    check_weighting(weighting)
    t = np.asarray(t, dtype=float)
    if weighting == "uniform":
        return np.ones_like(t)
    return np.power(check_gamma(gamma), t)


@dataclass(frozen=True)
class EpisodeSums:
    """Per-episode weighted sums of one log under one weighting.

    ``table[e, j]`` is the sum over the steps of episode ``episodes[e]`` of ``QUANTITIES[j]``:
    ``w``, ``w*C``, ``w*I``, ``w*(1-I)*Cn``, ``w*I*Ch``, ``w*Cn``.
    """

    weighting: str
    gamma: float
    episodes: np.ndarray
    table: np.ndarray

    @property
    def n_episodes(self) -> int:
        return int(self.table.shape[0])

    def totals(self) -> dict[str, float]:
        return {q: float(v) for q, v in zip(QUANTITIES, self.table.sum(axis=0), strict=True)}


def episode_sums(steps: pd.DataFrame, *, gamma: float, weighting: str, validate: bool = True) -> EpisodeSums:
    """Sum the weighted indicators of ``steps`` per episode (see :class:`EpisodeSums`)."""
    check_weighting(weighting)
    gamma = check_gamma(gamma)
    df = validate_steps(steps) if validate else steps
    w = step_weights(df["t"].to_numpy(), weighting, gamma)
    i = df["intervene"].to_numpy(dtype=float)
    cn = df["violation_novice"].to_numpy(dtype=float)
    ch = df["violation_human"].to_numpy(dtype=float)
    c = df["violation_behavior"].to_numpy(dtype=float)
    per_step = np.column_stack([w, w * c, w * i, w * (1 - i) * cn, w * i * ch, w * cn])
    ep = df["episode"].to_numpy()
    starts = np.flatnonzero(np.r_[True, ep[1:] != ep[:-1]])
    # np.add.reduceat sums each contiguous block; rows of an episode are contiguous (validated)
    table = np.add.reduceat(per_step, starts, axis=0)
    return EpisodeSums(weighting=weighting, gamma=gamma, episodes=ep[starts], table=table)


def _div(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    num = np.asarray(num, dtype=float)
    den = np.asarray(den, dtype=float)
    out = np.full(np.broadcast(num, den).shape, np.nan)
    np.divide(num, den, out=out, where=den > 0)
    return out


def ratios(totals: dict[str, np.ndarray], n_episodes: int | np.ndarray) -> dict[str, np.ndarray]:
    """The statistics of :data:`STATISTICS` from summed quantities (scalars or arrays of resamples)."""
    w, wc, wi = totals["w"], totals["wC"], totals["wI"]
    return {
        "S": _div(wc, n_episodes),
        "W": _div(w, n_episodes),
        "psi": _div(wi, w),
        "kappa_hat": _div(totals["wMiss"], w),
        "epsilon_hat": _div(totals["wICh"], wi),
        "kappa_eff": _div(totals["wMiss"], totals["wCn"]),
        "rate": _div(wc, w),
    }


def point_estimates(steps: pd.DataFrame | EpisodeSums, *, gamma: float | None = None,
                    weighting: str = "discounted") -> dict[str, float]:
    """Point values of S, W, psi, kappa_hat, epsilon_hat, kappa_eff and rate under one weighting."""
    sums = steps if isinstance(steps, EpisodeSums) else episode_sums(steps, gamma=gamma, weighting=weighting)
    return {k: float(v) for k, v in ratios(sums.totals(), sums.n_episodes).items()}


# -- episode bootstrap and binomial intervals of a log -------------------------------------
def resample_counts(n_episodes: int, n_resamples: int, seed: int, chunk: int = 256):
    """Yield ``(b, n_episodes)`` arrays: how often each episode is drawn in each bootstrap resample."""
    rng = np.random.default_rng(seed)
    done = 0
    while done < n_resamples:
        b = min(chunk, n_resamples - done)
        idx = rng.integers(0, n_episodes, size=(b, n_episodes))
        flat = idx + (np.arange(b)[:, None] * n_episodes)
        counts = np.bincount(flat.ravel(), minlength=b * n_episodes).reshape(b, n_episodes)
        yield counts
        done += b


def bootstrap_ratios(sums: Sequence[EpisodeSums], *, n_resamples: int = 2000,
                     seed: int = 0) -> list[dict[str, np.ndarray]]:
    """Episode-bootstrap replicates of :func:`ratios` for each of ``sums`` (same resamples for all).

    Every element of ``sums`` must come from the same log (same episodes). Returns one dict per element,
    each statistic an array of ``n_resamples`` values.
    """
    if not sums:
        return []
    n = sums[0].n_episodes
    if any(s.n_episodes != n for s in sums):
        raise ValueError("bootstrap_ratios: all EpisodeSums must hold the same episodes")
    if n_resamples < 1:
        raise ValueError(f"n_resamples must be >= 1, got {n_resamples}")
    tables = np.concatenate([s.table for s in sums], axis=1)
    totals = np.concatenate([counts @ tables for counts in resample_counts(n, n_resamples, seed)], axis=0)
    q = len(QUANTITIES)
    out = []
    for k in range(len(sums)):
        block = totals[:, k * q:(k + 1) * q]
        out.append(ratios({name: block[:, j] for j, name in enumerate(QUANTITIES)}, n))
    return out


def binomial_intervals(steps: pd.DataFrame, *, gamma: float, weighting: str,
                       confidence: float) -> dict[str, Estimate]:
    """Binomial intervals of the rates psi, kappa_hat, epsilon_hat, kappa_eff, rate (``steps`` validated)."""
    w = step_weights(steps["t"].to_numpy(), weighting, gamma)
    i = steps["intervene"].to_numpy(dtype=float)
    cn = steps["violation_novice"].to_numpy(dtype=float)
    ch = steps["violation_human"].to_numpy(dtype=float)
    c = steps["violation_behavior"].to_numpy(dtype=float)
    miss = (1 - i) * cn
    on, viol = i == 1, cn == 1
    return {
        "psi": weighted_rate_interval(i, w, confidence),
        "kappa_hat": weighted_rate_interval(miss, w, confidence),
        "epsilon_hat": weighted_rate_interval(ch[on], w[on], confidence),
        "kappa_eff": weighted_rate_interval(miss[viol], w[viol], confidence),
        "rate": weighted_rate_interval(c, w, confidence),
    }


def estimate(steps: pd.DataFrame, *, gamma: float, weighting: str = "discounted", confidence: float = 0.99,
             interval: str = "bootstrap", n_resamples: int = 2000, seed: int = 0) -> dict[str, Estimate]:
    """Every statistic of :data:`STATISTICS` under one weighting, each with its interval.

    ``interval="bootstrap"`` (default): episode bootstrap for all of them. ``interval="binomial"``:
    binomial intervals for the rates (see :func:`weighted_rate_interval`), episode bootstrap for S and W
    (they are means over episodes). With fewer than 2 episodes no bootstrap interval exists (NaN).
    """
    if interval not in ("bootstrap", "binomial"):
        raise ValueError(f"interval must be 'bootstrap' or 'binomial', got {interval!r}")
    confidence = check_confidence(confidence)
    df = validate_steps(steps)
    sums = episode_sums(df, gamma=gamma, weighting=weighting, validate=False)
    point = ratios(sums.totals(), sums.n_episodes)
    if sums.n_episodes >= 2:
        boot = bootstrap_ratios([sums], n_resamples=n_resamples, seed=seed)[0]
        out = {k: percentile_interval(boot[k], point[k], confidence) for k in STATISTICS}
    else:
        out = {k: Estimate(float(point[k]), np.nan, np.nan) for k in STATISTICS}
    if interval == "binomial":
        out.update(binomial_intervals(df, gamma=sums.gamma, weighting=weighting, confidence=confidence))
    return out
