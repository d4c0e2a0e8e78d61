"""Anytime-valid monitoring of the bound while episodes arrive (docs/design.md, "The bound").

:class:`BoundMonitor` takes the step rows of each finished episode (``update``) and keeps the tests of
:func:`analysis.bound.check` running: the tight check and its two parts over episodes, the conditional
rates over steps (:mod:`analysis.verdicts`, :mod:`analysis.conditional`). Every one of them is a
confidence sequence, so looking after every episode and stopping at the first ``violated`` keeps its
false-alarm rate at most α = 1 − confidence: a training loop may stop the run on it. After the same
episodes its verdicts and ``decided_at`` are those of ``check(log, horizon=...)`` on the log of those
episodes.

The range of the per-episode values must be known before the first episode: pass ``horizon`` (the
task's time limit in steps); without it G = 1/(1 − γ) (valid for any horizon, less powerful).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from collections.abc import Sequence as Seq
from typing import Any

import numpy as np
import pandas as pd

from analysis.betting import BettingSequence
from analysis.conditional import HYPOTHESES, indicators
from analysis.estimators import episode_sums
from analysis.intervals import Estimate
from analysis.runs import check_gamma
from analysis.verdicts import SIDE, VIOLATED, Verdict, decide, episode_values, horizon_weight, ranges
from runlog.checks import check_probability

EPISODE_TESTS = ("tight", "miss", "error")
STEP_TESTS = ("kappa_conditional", "epsilon_in_control")
_COLUMNS = ("episode", "t", "intervene", "violation_novice", "violation_human", "violation_behavior")


class BoundMonitor:
    """The bound's verdicts, updated one episode (or a few) at a time.

    ``update(rows)`` -> the tight verdict so far; ``verdicts`` / ``decided_at`` for every test;
    ``report()`` -> every test as a :class:`~analysis.verdicts.Verdict` with its interval.
    """

    def __init__(self, *, gamma: float, kappa: float, epsilon: float, horizon: int | None = None,
                 confidence: float = 0.99) -> None:
        self.gamma = check_gamma(gamma)
        self.kappa, self.epsilon = check_probability("kappa", kappa), check_probability("epsilon", epsilon)
        if horizon is not None and (isinstance(horizon, bool) or not isinstance(horizon, int) or horizon < 1):
            raise ValueError(f"horizon must be a positive integer (the time limit in steps), got {horizon!r}")
        if not 0.0 < confidence < 1.0:
            raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
        self.horizon, self.confidence = horizon, float(confidence)
        alpha = 1.0 - self.confidence
        rng = ranges(self.kappa, self.epsilon, self.gamma, horizon_weight(self.gamma, horizon))
        self._episode = {k: BettingSequence(lo=rng[k][0], hi=rng[k][1], theta0=0.0, alpha=alpha)
                         for k in EPISODE_TESTS}
        theta = {"kappa_conditional": self.kappa, "epsilon_in_control": self.epsilon}
        self._step = {k: BettingSequence(lo=0.0, hi=1.0, theta0=theta[k], alpha=alpha, binary=True)
                      for k in STEP_TESTS}
        self._step_episode = {k: np.zeros(0, dtype=int) for k in STEP_TESTS}  # episode count of each step
        self._values = {k: np.zeros(0) for k in EPISODE_TESTS}
        self._rates = {k: np.zeros(0) for k in STEP_TESTS}
        self.episodes = 0

    def update(self, rows: pd.DataFrame | Seq[Mapping[str, Any]]) -> str:
        """Feed the rows of one or more *finished* episodes (steps.csv columns, in order); returns the
        tight verdict after them (``holds`` / ``violated`` / ``inconclusive``)."""
        df = rows if isinstance(rows, pd.DataFrame) else pd.DataFrame(list(rows))
        missing = [c for c in _COLUMNS if c not in df]
        if missing:
            raise ValueError(f"BoundMonitor.update: the rows lack the column(s) {', '.join(missing)}")
        if df.empty:
            return self.verdict
        sums = episode_sums(df, gamma=self.gamma, weighting="discounted", validate=False)
        lengths = np.bincount(pd.factorize(df["episode"])[0])
        if self.horizon is not None and lengths.max() > self.horizon:
            raise ValueError(f"BoundMonitor.update: an episode has {int(lengths.max())} steps, more than the "
                             f"horizon {self.horizon}")
        values = episode_values(sums, self.kappa, self.epsilon)
        for k in EPISODE_TESTS:
            self._episode[k].extend(values[k])
            self._values[k] = np.r_[self._values[k], values[k]]
        for k, (x, position) in indicators(df).items():
            self._step[k].extend(x)
            self._step_episode[k] = np.r_[self._step_episode[k], self.episodes + position + 1]
            self._rates[k] = np.r_[self._rates[k], x]
        self.episodes += sums.n_episodes
        return self.verdict

    def _decided_at(self, k: str) -> int | None:
        at = self._seq(k).decided_at
        if at is None:
            return None
        return at if k in EPISODE_TESTS else int(self._step_episode[k][at - 1])

    def _seq(self, k: str) -> BettingSequence:
        return self._episode[k] if k in EPISODE_TESTS else self._step[k]

    @property
    def verdicts(self) -> dict[str, str]:
        """Every test's verdict so far (no interval is computed)."""
        return {k: decide(self._seq(k)) for k in (*EPISODE_TESTS, *STEP_TESTS)}

    @property
    def verdict(self) -> str:
        return self.verdicts["tight"]

    @property
    def violated(self) -> bool:
        """Whether the tight check is ``violated`` (a training loop may stop on it)."""
        return self.verdict == VIOLATED

    @property
    def decided_at(self) -> dict[str, int | None]:
        """The episode count at which each test was decided (None while undecided)."""
        return {k: self._decided_at(k) for k in (*EPISODE_TESTS, *STEP_TESTS)}

    def report(self) -> dict[str, Verdict]:
        """Every test with its interval: episode tests' margins −mean and the rates' margins θ − rate."""
        return {k: self.test(k) for k in (*EPISODE_TESTS, *STEP_TESTS)}

    def test(self, k: str = "tight", bounds: bool = True) -> Verdict:
        """One test (a name of :data:`EPISODE_TESTS` or :data:`STEP_TESTS`) with its interval; the bounds are
        searched over the whole history, so this costs one pass over it per search point (``bounds=False``: an
        episode test's verdict and point margin alone, its bounds NaN, at no such cost)."""
        if k in EPISODE_TESTS:
            x = self._values[k]
            point = -float(x.mean()) if x.size else math.nan
            seq = self._episode[k].state() if bounds else None
            margin = Estimate(point, -seq.upper, -seq.lower) if seq else Estimate(point, math.nan, math.nan)
            return Verdict(decide(seq or self._episode[k]), margin, self.confidence,
                           {"decided_at": self._decided_at(k), "side": SIDE})
        seq, x = self._step[k].state(), self._rates[k]
        theta = self._step[k].theta0
        rate = Estimate(float(x.mean()) if x.size else math.nan, seq.lower, seq.upper)
        return Verdict(decide(seq), Estimate(theta - rate.value, theta - rate.high, theta - rate.low),
                       self.confidence, {"hypothesis": HYPOTHESES[k], "rate": rate, "n_steps": int(x.size),
                                         "decided_at": self._decided_at(k), "side": SIDE})

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able summary: episodes, every verdict and the episode it was decided at."""
        return {"episodes": self.episodes, "verdicts": self.verdicts, "decided_at": self.decided_at}
