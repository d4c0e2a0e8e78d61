"""Anytime-valid one-sided tests and confidence sequences for the mean of bounded variables, by betting.

After Waudby-Smith & Ramdas, "Estimating means of bounded random variables by betting" (JRSS-B 2024).
Observations x_1, x_2, ... lie in a range [lo, hi] known in advance; y = (x − lo)/(hi − lo) ∈ [0, 1] and
m = (θ − lo)/(hi − lo). The null hypothesis of the side ``above`` at θ is E[x_i | x_1..x_{i−1}] ≤ θ for
every i (i.i.d. draws with mean ≤ θ are a special case; so are the episodes of a learning novice each of
which meets the hypothesis given the past). A gambler betting on "the mean exceeds θ" holds the wealth

    K_n(θ) = w_k Π_{i≤n} (1 + f_i c (y_i/m − 1)) + w_a Π_{i≤n} (1 + min(c/m0, c/m)(y_i − m))
             + w_p Π_{i≤n} (1 + min(λ_i, c/m)(y_i − m)),

an average of three bettors (weights :data:`WEIGHTS`, c = CAP < 1, m0 the tested θ0 scaled). Every factor is at
least 1 − c > 0 and has conditional mean ≤ 1 under the null, because f_i ∈ [0, 1] and λ_i ≥ 0 depend on
y_1..y_{i−1} only; so K_n(θ) is a non-negative supermartingale with K_0 = 1, and by Ville's inequality
P(sup_n K_n(θ) ≥ 1/α) ≤ α. "The mean exceeds θ" is concluded at the first n with K_n(θ) ≥ 1/α; the chance
of ever concluding it wrongly is at most α -- at every n, however n was chosen or the sampling stopped.
The side ``below`` mirrors it (y → 1 − y, m → 1 − m).

The bets. f_i is the Kelly (growth-rate optimal) fraction at the tested θ0, fitted on y_1..y_{i−1}
(f_1 = 1/2; :mod:`analysis.kelly`). The all-in bettor stakes the largest safe bet at θ0 from the first
observation on (f = 1): it wins the few-episode tests where the evidence is consistent, which a learning
bettor reaches only after its first, cautious bets (issue #35: at 10 episodes, the delay-2 and ε-0.3-as-0.05
claims of bench/diagnostics/bound_calibration.py); where an episode falls near the bottom of the range it loses almost
all of its share, and the Kelly bettor carries the test. λ_i = sqrt(2 log(1/α) / (σ̂²_{i−1} i log(1 + i))),
σ̂² a running variance with prior 1/4, is the predictable plug-in bet of Waudby-Smith & Ramdas: it makes the
interval informative away from θ0. No bet depends on the θ being tested (the all-in and plug-in bets are only
capped at the largest safe bet c/m), so K_n(θ) decreases in θ (increases, for
``below``), and the bounds L_n = sup{θ : K_n(θ) ≥ 1/α}, U_n = inf{θ : K_n^below(θ) ≥ 1/α} are found by
bisection (the value returned is a rejected one: conservative). Intersected over n (the running maximum
of L_n, minimum of U_n) they stay valid at every n at once: a confidence sequence. Each bound is one-sided at level
1 − α; [L, U] is a two-sided 1 − 2α interval. The rule for the bets changes the power, never the validity.
A bet sized for a fixed number of observations (Waudby-Smith & Ramdas' hedged capital, λ ∝ 1/sqrt(N σ̂²))
was tried for issue #35 and is far weaker here: the range is much wider than the spread of the values,
so its bets stay far below the largest safe one (bench/README.md).

At θ = lo (m = 0) the null "mean ≤ lo" says every x is lo: one x above it refutes it with certainty (and
at θ = hi mirrored); a θ outside [lo, hi] is refuted by the range itself, at the first observation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from analysis.kelly import CAP, CELLS, FIRST_FRACTION, SIDES, excess, kelly, kelly_binary, mirror, refit_points

#: the shares of the wealth the three bettors start with: Kelly, all-in, plug-in (see the module docstring). The
#: plug-in keeps its 0.2 of the first version (the interval); the Kelly bettor's 0.8 is split with the all-in one
#: (chosen on pilot rollouts, seeds 200000+, not the bench's; the validity does not depend on it)
WEIGHTS = (0.4, 0.4, 0.2)
_GRID = 16           # the root searches evaluate 15 inner points per round ...
_ROUNDS = 7          # ... for 7 rounds: to 16^-7 ≈ 4e-9 of the range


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


def predictable_variance(y: np.ndarray) -> np.ndarray:
    """σ̂²_{i−1}: the running variance of y_1..y_{i−1} with prior 1/4 (σ̂²_0 = 1/4), for every i."""
    t = np.arange(1, y.size + 1, dtype=float)
    mu = (0.5 + np.cumsum(y)) / (t + 1)
    var = (0.25 + np.cumsum((y - mu) ** 2)) / (t + 1)
    return np.r_[0.25, var[:-1]][: y.size]


def plug_in_bets(y: np.ndarray, alpha: float) -> np.ndarray:
    """λ_i = sqrt(2 log(1/α) / (σ̂²_{i−1} i log(1 + i))) from y_1..y_{i−1} (σ̂²_0 = 1/4)."""
    t = np.arange(1, y.size + 1, dtype=float)
    return np.sqrt(2.0 * math.log(1.0 / alpha) / (predictable_variance(y) * t * np.log1p(t)))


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


def log_factors(y: np.ndarray, m: np.ndarray | float, side: str, f: np.ndarray, lam: np.ndarray,
                m0: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """log of each factor of the three bettors (Kelly, all-in, plug-in) at ``m`` (broadcast against ``y``);
    ``m0`` is the tested value, at which the all-in bettor stakes the largest safe bet."""
    with np.errstate(invalid="ignore"):
        k = np.where(f > 0, np.log1p(f * CAP * excess(y, m, side)), 0.0)  # no bet: factor 1, even at m = 0
    u, mm = mirror(y, m, side)
    all_in = CAP / (m0 if side == "above" else 1.0 - m0)
    with np.errstate(divide="ignore"):
        a = np.log1p(np.minimum(all_in, CAP / mm) * (u - mm))
        p = np.log1p(np.minimum(lam, CAP / mm) * (u - mm))
    return k, a, p


def mix(*logs: np.ndarray) -> np.ndarray:
    """log of the averaged wealth Σ_j w_j K_j of the bettors' log wealths ``logs`` (weights :data:`WEIGHTS`)."""
    terms = [math.log(w) + x for w, x in zip(WEIGHTS, logs, strict=True) if w > 0]
    return np.logaddexp.reduce(np.broadcast_arrays(*terms), axis=0)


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
        self.log_k = {s: np.zeros(len(WEIGHTS)) for s in SIDES}  # (Kelly, all-in, plug-in) log wealth at θ0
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
                steps = np.column_stack([np.where(off, np.inf, 0.0)] * len(WEIGHTS))
            else:
                steps = np.column_stack(log_factors(y, self.m0, side, self.f[side][start:], lam[start:], self._pilot))
            path = self.log_k[side] + np.cumsum(steps, axis=0)
            if self.at[side] is None:
                hit = np.flatnonzero(mix(*path.T) >= self.threshold)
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
            b = bounds(self.y, self.f, plug_in_bets(self.y, self.alpha), self.threshold, self._pilot)
            if self.at["above"] is not None:  # m0 was rejected at that n
                b["above"] = max(b["above"], self.m0)
            if self.at["below"] is not None:
                b["below"] = min(b["below"], self.m0)
            self._bounds = (self.n, b)
        w, b = self.hi - self.lo, self._bounds[1]
        return Sequence(self.n, self.theta0, self.alpha, self.lo + w * b["above"], self.lo + w * b["below"],
                        self.at["above"], self.at["below"], self.lo, self.hi)


def bounds(y: np.ndarray, f: dict[str, np.ndarray], lam: np.ndarray, threshold: float,
           m0: float) -> dict[str, float]:
    """The lower (``above``) and upper (``below``) bound, in scaled units, intersected over every n so far.

    The largest of the lower bounds at each n is sup{m : max_n K_n(m) ≥ 1/α}, and max_n K_n(m) is monotone
    in m like each K_n(m): one search on m, each point a cumulative sum over the observations."""
    out = {}
    size = max(1, CELLS // max(y.size, 1))
    for side in SIDES:
        def rejects(m: np.ndarray, side: str = side) -> np.ndarray:  # (1, k) -> (1, k)
            res = []
            for part in np.array_split(m.ravel(), max(1, math.ceil(m.size / size))):
                logs = log_factors(y[None, :], part[:, None], side, f[side][None, :], lam[None, :], m0)
                res.append(mix(*(np.cumsum(x, axis=1) for x in logs)).max(axis=1) >= threshold)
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
