"""The Kelly bettor of :mod:`analysis.betting`: the fraction of the largest safe bet that maximises the past
log wealth at the tested value (growth-rate optimal), fitted on the observations before each bet.

Observations are scaled to y ∈ [0, 1]; betting on "the mean exceeds m" a fraction f of the largest safe bet
pays 1 + f c (y/m − 1) (``above``), its mirror image 1 + f c ((1 − y)/(1 − m) − 1) (``below``); c = :data:`CAP`.
A fraction is predictable (fitted on y_1..y_{i−1}), so any rule for it keeps the test valid; this one grows
the wealth fastest on the past. Generic observations: safeguarded Newton steps on the concave past log
wealth, refitted at every step up to 64, then at the first step of each factor-1.05 band. 0/1 observations:
the closed form, at every step.
"""

from __future__ import annotations

import math

import numpy as np

CAP = 0.99           #: c: a bet risks at most this fraction of the wealth
FIRST_FRACTION = 0.5  #: the Kelly bettor's first fraction (no data yet)
SIDES = ("above", "below")
CELLS = 1 << 22       #: the largest (points × grid × observations) array built at once
_NEWTON = 40         # safeguarded Newton steps of a Kelly fit
_EVERY_STEP = 64      # the Kelly fraction is refitted at every step up to here, then at factor-1.05 steps
_GROWTH = 1.05


def mirror(y: np.ndarray, m: np.ndarray | float, side: str) -> tuple[np.ndarray, np.ndarray]:
    if side not in SIDES:
        raise ValueError(f"side must be 'above' or 'below', got {side!r}")
    m = np.asarray(m, dtype=float)
    return (y, m) if side == "above" else (1.0 - y, 1.0 - m)


def excess(y: np.ndarray, m: np.ndarray | float, side: str) -> np.ndarray:
    """The payoff per unit of the largest safe bet: y/m − 1 (``above``) or (1 − y)/(1 − m) − 1 (``below``)."""
    u, mm = mirror(y, m, side)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(u > 0, u / mm, 0.0) - 1.0


def refit_points(start: int, stop: int) -> np.ndarray:
    """The steps i in [start, stop) (0-based, i ≥ 1) at which the Kelly fraction is refitted: every step
    below 64, then the first step of each factor-1.05 band; in between the fraction is held."""
    i = np.arange(max(start, 1), stop)
    band = np.floor(np.log(i) / math.log(_GROWTH))
    prev = np.floor(np.log(np.maximum(i - 1, 1)) / math.log(_GROWTH))
    return i[(i < _EVERY_STEP) | (band != prev)]


def kelly(a: np.ndarray, points: np.ndarray) -> np.ndarray:
    """For each i in ``points``: the f in [0, 1] maximising the concave Σ_{j<i} log(1 + f c a_j), by Newton
    steps from the quadratic approximation, kept inside a bracket of the slope's sign change (any
    predictable f is valid; this one grows the wealth fastest on the past). ``a`` may be (rows, n), each
    row its own payoffs: the result is then (rows, len(points))."""
    a = np.asarray(a, dtype=float)
    if a.ndim == 2:
        return kelly_rows(np.repeat(a, points.size, axis=0), np.tile(points, a.shape[0])).reshape(a.shape[0], -1)
    return kelly_rows(np.broadcast_to(a, (points.size, a.size)), points)


def kelly_rows(a: np.ndarray, points: np.ndarray) -> np.ndarray:
    """:func:`kelly` for one row of payoffs per point."""
    if points.size == 0:
        return np.zeros(0)
    n = int(points.max())
    if points.size * n > CELLS and points.size > 1:
        size = max(1, CELLS // n)
        return np.concatenate([kelly_rows(a[i:i + size], points[i:i + size]) for i in range(0, points.size, size)])
    ca = np.where(np.arange(n)[None, :] < points[:, None], CAP * a[:, :n], 0.0)

    def slope(f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r = ca / (1.0 + f[:, None] * ca)
        return r.sum(axis=1), -(r * r).sum(axis=1)

    g0, h0 = slope(np.zeros(points.size))
    g1, _ = slope(np.ones(points.size))
    low, high = np.zeros(points.size), np.ones(points.size)
    f = np.clip(np.divide(g0, -h0, out=np.full(points.size, 0.5), where=h0 < 0), 1e-6, 1 - 1e-6)
    for _ in range(_NEWTON):
        g, h = slope(f)
        up = g > 0
        low, high = np.where(up, f, low), np.where(up, high, f)
        step = f - g / np.where(h < 0, h, -1.0)
        new = np.where((step > low) & (step < high), step, 0.5 * (low + high))
        if np.abs(new - f).max() < 1e-11:
            f = new
            break
        f = new
    return np.where(g1 >= 0, 1.0, np.where(g0 > 0, f, 0.0))


def kelly_binary(y: np.ndarray, m: float, side: str) -> np.ndarray:
    """The Kelly fractions of 0/1 observations in closed form: (p − m)/(c(1 − m)) clipped to [0, 1], p the
    frequency of the winning outcome so far (the maximiser :func:`kelly` finds, refitted at every step)."""
    u, mm = mirror(y, m, side)
    p = np.cumsum(u)[:-1] / np.arange(1, y.size)
    return np.r_[FIRST_FRACTION, np.clip((p - mm) / (CAP * (1.0 - mm)), 0.0, 1.0)][: y.size]
