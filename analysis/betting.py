"""Anytime-valid one-sided tests and confidence sequences for the mean of bounded variables, by betting.

After Waudby-Smith & Ramdas, "Estimating means of bounded random variables by betting" (JRSS-B 2024).
Observations x_1, x_2, ... lie in a range [lo, hi] known in advance; y = (x − lo)/(hi − lo) ∈ [0, 1] and
m = (θ − lo)/(hi − lo). The null hypothesis of the side ``above`` at θ is E[x_i | x_1..x_{i−1}] ≤ θ for
every i (i.i.d. draws with mean ≤ θ are a special case; so are the episodes of a learning novice each of
which meets the hypothesis given the past). A gambler betting on "the mean exceeds θ" holds the wealth

    K_n(θ) = w Π_{i≤n} (1 + f_i c (y_i/m − 1)) + (1 − w) Π_{i≤n} (1 + min(λ_i, c/m)(y_i − m)),

an average of two bettors (w = KELLY_WEIGHT, c = CAP < 1). Every factor is at least 1 − c > 0 and has
conditional mean ≤ 1 under the null, because f_i ∈ [0, 1] and λ_i ≥ 0 depend on y_1..y_{i−1} only; so
K_n(θ) is a non-negative supermartingale with K_0 = 1, and by Ville's inequality
P(sup_n K_n(θ) ≥ 1/α) ≤ α. "The mean exceeds θ" is concluded at the first n with K_n(θ) ≥ 1/α; the chance
of ever concluding it wrongly is at most α -- at every n, however n was chosen or the sampling stopped.
The side ``below`` mirrors it (y → 1 − y, m → 1 − m).

The bets. f_i is the Kelly (growth-rate optimal) fraction at the tested θ0, fitted on y_1..y_{i−1}
(f_1 = 1/2): the power of the test of θ0. λ_i = sqrt(2 log(1/α) / (σ̂²_{i−1} i log(1 + i))), σ̂² a running
variance with prior 1/4, is the predictable plug-in bet of Waudby-Smith & Ramdas: it makes the interval
informative away from θ0. Neither depends on the θ being tested, so K_n(θ) decreases in θ (increases, for
``below``), and the bounds L_n = sup{θ : K_n(θ) ≥ 1/α}, U_n = inf{θ : K_n^below(θ) ≥ 1/α} are found by
bisection (the value returned is a rejected one: conservative). Intersected over n (the running maximum
of L_n, minimum of U_n) they stay valid at every n at once: a confidence sequence. Each bound is one-sided at level
1 − α; [L, U] is a two-sided 1 − 2α interval. The rule for the bets changes the power, never the validity.

At θ = lo (m = 0) the null "mean ≤ lo" says every x is lo: one x above it refutes it with certainty (and
at θ = hi mirrored); a θ outside [lo, hi] is refuted by the range itself, at the first observation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

CAP = 0.99           #: c: a bet risks at most this fraction of the wealth
FIRST_FRACTION = 0.5  #: the Kelly bettor's first fraction (no data yet)
KELLY_WEIGHT = 0.8    #: w: the share of the wealth the Kelly bettor starts with
SIDES = ("above", "below")
_GRID = 16           # the root searches evaluate 15 inner points per round ...
_ROUNDS = 7          # ... for 7 rounds: to 16^-7 ≈ 4e-9 of the range
_NEWTON = 40         # safeguarded Newton steps of a Kelly fit
_EVERY_STEP = 64      # the Kelly fraction is refitted at every step up to here, then at factor-1.05 steps
_GROWTH = 1.05
_CELLS = 1 << 22      # the largest (points × grid × observations) array built at once


def check_range(lo: float, hi: float) -> tuple[float, float]:
    lo, hi = float(lo), float(hi)
    if not (math.isfinite(lo) and math.isfinite(hi) and hi > lo):
        raise ValueError(f"the range of the observations must be finite with hi > lo, got [{lo}, {hi}]")
    return lo, hi


def scale(x: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """``x`` in [lo, hi] mapped to [0, 1]; a value outside the range is an error (the test relies on it)."""
    lo, hi = check_range(lo, hi)
    x = np.asarray(x, dtype=float).ravel()
    tol = 1e-9 * (hi - lo)
    if x.size and (np.isnan(x).any() or x.min() < lo - tol or x.max() > hi + tol):
        raise ValueError(f"an observation lies outside its stated range [{lo:.6g}, {hi:.6g}]: "
                         f"min {np.nanmin(x):.6g}, max {np.nanmax(x):.6g}")
    return np.clip((x - lo) / (hi - lo), 0.0, 1.0)


def _mirror(y: np.ndarray, m: np.ndarray | float, side: str) -> tuple[np.ndarray, np.ndarray]:
    if side not in SIDES:
        raise ValueError(f"side must be 'above' or 'below', got {side!r}")
    m = np.asarray(m, dtype=float)
    return (y, m) if side == "above" else (1.0 - y, 1.0 - m)


def excess(y: np.ndarray, m: np.ndarray | float, side: str) -> np.ndarray:
    """The payoff per unit of the largest safe bet: y/m − 1 (``above``) or (1 − y)/(1 − m) − 1 (``below``)."""
    u, mm = _mirror(y, m, side)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(u > 0, u / mm, 0.0) - 1.0


def plug_in_bets(y: np.ndarray, alpha: float) -> np.ndarray:
    """λ_i = sqrt(2 log(1/α) / (σ̂²_{i−1} i log(1 + i))) from y_1..y_{i−1} (σ̂²_0 = 1/4)."""
    t = np.arange(1, y.size + 1, dtype=float)
    mu = (0.5 + np.cumsum(y)) / (t + 1)
    var = (0.25 + np.cumsum((y - mu) ** 2)) / (t + 1)
    prev = np.r_[0.25, var[:-1]][: y.size]
    return np.sqrt(2.0 * math.log(1.0 / alpha) / (prev * t * np.log1p(t)))


def refit_points(start: int, stop: int) -> np.ndarray:
    """The steps i in [start, stop) (0-based, i ≥ 1) at which the Kelly fraction is refitted: every step
    below 64, then the first step of each factor-1.05 band; in between the fraction is held."""
    i = np.arange(max(start, 1), stop)
    band = np.floor(np.log(i) / math.log(_GROWTH))
    prev = np.floor(np.log(np.maximum(i - 1, 1)) / math.log(_GROWTH))
    return i[(i < _EVERY_STEP) | (band != prev)]


def boundary(holds, yes: np.ndarray, no: np.ndarray, rounds: int = _ROUNDS) -> np.ndarray:
    """Where a monotone condition stops holding, for a batch: ``holds(x)`` maps an array (B, k) to booleans,
    true at ``yes`` and false at ``no`` (either order), true on one side of one point in between. Returns
    the last point known to hold (a grid of _GRID points per round, _ROUNDS rounds)."""
    yes, no = np.asarray(yes, dtype=float).copy(), np.asarray(no, dtype=float).copy()
    steps = np.arange(1, _GRID) / _GRID
    for _ in range(rounds):
        grid = yes[:, None] + (no - yes)[:, None] * steps[None, :]
        h = holds(grid)
        last = h.sum(axis=1)  # holds on a prefix of the grid (monotone)
        rows = np.arange(yes.size)
        new_yes = np.where(last > 0, grid[rows, np.maximum(last - 1, 0)], yes)
        no = np.where(last < _GRID - 1, grid[rows, np.minimum(last, _GRID - 2)], no)
        yes = new_yes
    return yes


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
    if points.size * n > _CELLS and points.size > 1:
        size = max(1, _CELLS // n)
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
    u, mm = _mirror(y, m, side)
    p = np.cumsum(u)[:-1] / np.arange(1, y.size)
    return np.r_[FIRST_FRACTION, np.clip((p - mm) / (CAP * (1.0 - mm)), 0.0, 1.0)][: y.size]


def log_factors(y: np.ndarray, m: np.ndarray | float, side: str, f: np.ndarray,
                lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """log of each factor of the two bettors (Kelly, plug-in) at ``m`` (broadcast against ``y``)."""
    with np.errstate(invalid="ignore"):
        k = np.where(f > 0, np.log1p(f * CAP * excess(y, m, side)), 0.0)  # no bet: factor 1, even at m = 0
    u, mm = _mirror(y, m, side)
    with np.errstate(divide="ignore"):
        p = np.log1p(np.minimum(lam, CAP / mm) * (u - mm))
    return k, p


def mix(log_kelly: np.ndarray, log_plug_in: np.ndarray) -> np.ndarray:
    """log of the averaged wealth w K_kelly + (1 − w) K_plug_in."""
    return np.logaddexp(math.log(KELLY_WEIGHT) + log_kelly, math.log(1.0 - KELLY_WEIGHT) + log_plug_in)


@dataclass(frozen=True)
class Sequence:
    """A confidence sequence of one mean after ``n`` observations.

    ``lower`` / ``upper``: one-sided level-(1 − α) bounds on the mean (intersected over every n so far).
    ``above_at`` / ``below_at``: the first n (1-based) at which "mean > θ0" / "mean < θ0" was concluded at
    level α, or None. ``alpha`` is each side's level; [lo, hi] the stated range.
    """

    n: int
    theta0: float
    alpha: float
    lower: float
    upper: float
    above_at: int | None
    below_at: int | None
    lo: float
    hi: float

    @property
    def decided_at(self) -> int | None:
        """The first n at which either side concluded (None if neither did)."""
        at = [a for a in (self.above_at, self.below_at) if a is not None]
        return min(at) if at else None


class BettingSequence:
    """The two one-sided tests of θ0 and the confidence sequence of the mean, fed in time order.

    ``extend(x)`` appends observations and returns the verdict of each side (cheap: the tests run at
    every observation); :meth:`state` adds the bounds, intersected over every n (a search over the whole
    history, done when asked). Chunking never changes a result.
    ``binary=True`` declares 0/1 observations: closed-form Kelly fractions, refitted at every step.
    """

    def __init__(self, *, lo: float, hi: float, theta0: float, alpha: float, binary: bool = False) -> None:
        if not 0.0 < alpha < 1.0:
            raise ValueError(f"alpha must be in (0, 1), got {alpha!r}")
        self.lo, self.hi = check_range(lo, hi)
        self.theta0, self.alpha, self.binary = float(theta0), float(alpha), bool(binary)
        self.m0 = min(max((self.theta0 - self.lo) / (self.hi - self.lo), 0.0), 1.0)
        # θ0 outside the range: its side's null is impossible, concluded at the first observation
        self._outside = "above" if self.theta0 < self.lo else "below" if self.theta0 > self.hi else None
        self._pilot = min(max(self.m0, 1e-9), 1.0 - 1e-9)  # where the Kelly fractions are fitted
        self.threshold = math.log(1.0 / self.alpha)
        self.y = np.zeros(0)
        self.f = {s: np.zeros(0) for s in SIDES}
        self.log_k = {s: np.zeros(2) for s in SIDES}  # (Kelly, plug-in) log wealth at θ0
        self.at: dict[str, int | None] = dict.fromkeys(SIDES)
        self._bounds: tuple[int, dict[str, float]] = (0, {"above": 0.0, "below": 1.0})

    @property
    def n(self) -> int:
        return int(self.y.size)

    @property
    def above_at(self) -> int | None:
        return self.at["above"]

    @property
    def below_at(self) -> int | None:
        return self.at["below"]

    @property
    def decided_at(self) -> int | None:
        at = [a for a in self.at.values() if a is not None]
        return min(at) if at else None

    def _fractions(self, start: int) -> None:
        if self.binary:
            self.f = {side: kelly_binary(self.y, self._pilot, side) for side in SIDES}
            return
        pts = refit_points(start, self.n)
        fitted = kelly(np.stack([excess(self.y, self._pilot, side) for side in SIDES]), pts)
        for side, fit in zip(SIDES, fitted, strict=True):
            new = np.full(self.n - start, np.nan)
            if start == 0:
                new[0] = FIRST_FRACTION
            new[pts - start] = fit
            f = np.r_[self.f[side], new]
            for i in np.flatnonzero(np.isnan(f)):  # held between refits
                f[i] = f[i - 1]
            self.f[side] = f

    def _test(self, start: int, lam: np.ndarray) -> None:
        y = self.y[start:]
        for side in SIDES:
            if side == self._outside:
                self.at[side] = self.at[side] or 1
                continue
            if self.m0 == (0.0 if side == "above" else 1.0):  # "mean <= lo" (>= hi): one value off it refutes it
                off = (y > 0) if side == "above" else (y < 1)
                steps = np.column_stack([np.where(off, np.inf, 0.0)] * 2)
            else:
                steps = np.column_stack(log_factors(y, self.m0, side, self.f[side][start:], lam[start:]))
            path = self.log_k[side] + np.cumsum(steps, axis=0)
            if self.at[side] is None:
                hit = np.flatnonzero(mix(path[:, 0], path[:, 1]) >= self.threshold)
                if hit.size:
                    self.at[side] = start + int(hit[0]) + 1
            self.log_k[side] = path[-1]

    def extend(self, x: np.ndarray) -> dict[str, int | None]:
        """Append observations (each in [lo, hi]); returns the first n at which each side concluded."""
        y = scale(x, self.lo, self.hi)
        if y.size:
            if self.binary and not np.all((y == 0) | (y == 1)):
                raise ValueError("a binary sequence got an observation other than 0 or 1")
            start = self.n
            self.y = np.r_[self.y, y]
            self._fractions(start)
            self._test(start, plug_in_bets(self.y, self.alpha))
        return dict(self.at)

    def state(self) -> Sequence:
        """The tests and the bounds after the observations so far."""
        if self._bounds[0] != self.n:
            b = bounds(self.y, self.f, plug_in_bets(self.y, self.alpha), self.threshold)
            if self.at["above"] is not None:  # m0 was rejected at that n
                b["above"] = max(b["above"], self.m0)
            if self.at["below"] is not None:
                b["below"] = min(b["below"], self.m0)
            self._bounds = (self.n, b)
        w, b = self.hi - self.lo, self._bounds[1]
        return Sequence(self.n, self.theta0, self.alpha, self.lo + w * b["above"], self.lo + w * b["below"],
                        self.at["above"], self.at["below"], self.lo, self.hi)


def bounds(y: np.ndarray, f: dict[str, np.ndarray], lam: np.ndarray, threshold: float) -> dict[str, float]:
    """The lower (``above``) and upper (``below``) bound, in scaled units, intersected over every n so far.

    The largest of the lower bounds at each n is sup{m : max_n K_n(m) ≥ 1/α}, and max_n K_n(m) is monotone
    in m like each K_n(m): one search on m, each point a cumulative sum over the observations."""
    out = {}
    size = max(1, _CELLS // max(y.size, 1))
    for side in SIDES:
        def rejects(m: np.ndarray, side: str = side) -> np.ndarray:  # (1, k) -> (1, k)
            res = []
            for part in np.array_split(m.ravel(), max(1, math.ceil(m.size / size))):
                k, p = log_factors(y[None, :], part[:, None], side, f[side][None, :], lam[None, :])
                res.append(mix(np.cumsum(k, axis=1), np.cumsum(p, axis=1)).max(axis=1) >= threshold)
            return np.concatenate(res).reshape(m.shape)

        edge = np.array([0.0 if side == "above" else 1.0])
        if y.size == 0 or not rejects(edge[:, None])[0, 0]:
            out[side] = float(edge[0])
            continue
        out[side] = float(boundary(rejects, edge, 1.0 - edge)[0])
    return out


def sequence(x: np.ndarray, *, lo: float, hi: float, theta0: float, alpha: float,
             binary: bool = False) -> Sequence:
    """The confidence sequence of the mean of ``x`` (in time order, each in [lo, hi]) after all of it, and
    the two one-sided anytime-valid tests of θ0, each at level ``alpha`` (see the module docstring): the
    same as feeding ``x`` to a :class:`BettingSequence` in any chunks."""
    seq = BettingSequence(lo=lo, hi=hi, theta0=theta0, alpha=alpha, binary=binary)
    seq.extend(x)
    return seq.state()
