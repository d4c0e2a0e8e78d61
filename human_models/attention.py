"""How a simulated human's attention changes over a run: fatigue ramps and lapses (docs/design.md, "The human model").

* :class:`Clock` — the run's global step, shared by a human and its demonstrator (one tick per step, whoever
  acts) and kept in its checkpointed state.
* :class:`Ramp` — a parameter that moves linearly from its start value at step 0 to its end value at step
  ``horizon − 1`` (fatigue), constant before and after.
* :class:`Lapses` — bursty inattention: a two-state (attentive / lapsed) Markov chain over steps with
  stationary P(lapsed) = κ and mean lapse length L. From attentive the human lapses with probability
  p = κ / (L (1 − κ)); from lapsed it recovers with probability q = 1 / L. Then π_lapsed = p / (p + q) = κ
  and a lapse lasts a geometric number of steps of mean 1/q = L. The chain's lag-one correlation is
  1 − p − q = 1 − 1 / (L (1 − κ)), ≥ 0 iff L ≥ 1/(1 − κ): at L = 1/(1 − κ) the chain is the i.i.d. human
  (p = κ, q = 1 − κ), whose runs of misses have mean 1/(1 − κ); shorter lapses are refused
  (:meth:`~human_models.params.HumanParams.check`). κ = 0 is never lapsed, κ = 1 always (one lapse).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass
class Clock:
    """The global step: how many steps the human (or its demonstrator) has acted in this run."""

    step: int = 0

    def tick(self) -> int:
        """The current step; advances the clock by one."""
        step = self.step
        self.step += 1
        return step


@dataclass(frozen=True)
class Ramp:
    """``start`` at step 0, ``end`` at step ``horizon − 1``, linear in between (``end`` None: constant)."""

    start: float
    end: float | None = None
    horizon: int | None = None

    def __post_init__(self) -> None:
        if self.end is not None and (self.horizon is None or self.horizon < 1):
            raise ValueError(f"a fatigue ramp to {self.end!r} needs the run's step budget (horizon >= 1), "
                             f"got {self.horizon!r}")

    def fraction(self, step: int) -> float:
        """How far along the ramp ``step`` is: 0 at step 0, 1 from step ``horizon − 1`` on."""
        if self.end is None or self.horizon is None or self.horizon <= 1:
            return 0.0
        return min(max(step / (self.horizon - 1), 0.0), 1.0)

    def at(self, step: int) -> float:
        """The value at ``step``."""
        if self.end is None:
            return self.start
        return self.start + (self.end - self.start) * self.fraction(step)

    def steps_at(self, step: int) -> int:
        """The value at ``step`` rounded half up (a delay counts whole steps)."""
        return int(math.floor(self.at(step) + 0.5))


def lapse_transitions(kappa: float, length: float) -> tuple[float, float]:
    """``(p, q)``: P(attentive → lapsed) and P(lapsed → attentive) of the lapse chain (module docstring)."""
    if kappa <= 0.0:
        return 0.0, 1.0
    if kappa >= 1.0:
        return 1.0, 0.0
    return min(kappa / (length * (1.0 - kappa)), 1.0), 1.0 / length


class Lapses:
    """The attentive / lapsed chain; one uniform draw per step. The first step draws from the stationary law."""

    def __init__(self, length: float) -> None:
        self.length = float(length)
        self.lapsed: bool | None = None  # None: not started (the next step draws P(lapsed) = κ)

    def step(self, rng: np.random.Generator, kappa: float) -> bool:
        """Advance one step at miss rate ``kappa``; returns whether the human is lapsed at this step."""
        u = rng.random()
        if kappa <= 0.0 or kappa >= 1.0:
            self.lapsed = kappa >= 1.0
        elif self.lapsed is None:
            self.lapsed = u < kappa
        else:
            p, q = lapse_transitions(kappa, self.length)
            self.lapsed = u >= q if self.lapsed else u < p
        return self.lapsed
