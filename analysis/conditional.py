"""The human's own rates, tested per step: P(I = 0 | C_n = 1) ≤ κ and P(C_h = 1 | I = 1) ≤ ε.

The paper's D.2 bounds the *joint* rate E[(1 − I) C_n]; a simulated human's κ is the *conditional* miss
probability, and E[(1 − I) C_n] = P(I = 0 | C_n = 1) P(C_n = 1), so a human missing far more than κ passes
the joint form wherever the novice rarely violates. These verdicts test the human's rates themselves:

* ``kappa_conditional``: over the steps whose novice action violates (C_n = 1), in log order, the
  indicator of a miss (I = 0), against κ;
* ``epsilon_in_control``: over the steps in control (I = 1), the indicator of a violating human action
  (C_h = 1), against ε.

**Which assumption, and why per step.** Steps inside an episode are dependent, so K indicators are not K
independent trials in general, and an exact binomial interval on them is not valid in general. What the
test needs is the simulated human's model: *each* violating proposal is missed with probability at most
κ given everything before it (each action in control errs with probability at most ε), whatever the
state, the episode or the number of such steps. Under that hypothesis the indicators minus κ form a
supermartingale difference sequence, and the betting test of :mod:`analysis.betting` (0/1 observations,
θ0 = κ) is exact at every count of steps, under optional stopping, with K random. It is the hypothesis
the simulated human meets at delay 0 by construction; a human whose miss probability depends on the
state (lapses, fatigue, a delay: the steps of a pending reaction are let through with no draw) breaks it
and can be called ``violated`` even where its average rate is κ -- which is the point: it is not the
human the parameters describe. The episode-level tests of :mod:`analysis.verdicts` need no such model.

Each verdict's ``rate`` has the one-sided level-c bounds of the confidence sequence; ``clopper_pearson``
(scipy's exact binomial interval at 1 − 2α, each end one-sided at c) is beside it for reference: exact
only for K independent draws with K fixed in advance.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from analysis import intervals
from analysis.betting import sequence
from analysis.intervals import Estimate
from analysis.verdicts import SIDE, Verdict, decide

HYPOTHESES = {
    "kappa_conditional": "P(I = 0 | Cn = 1, the past) <= kappa at every step whose novice action violates",
    "epsilon_in_control": "P(Ch = 1 | I = 1, the past) <= epsilon at every step in control",
}
METHOD = "anytime-valid betting test over the steps (analysis.betting, 0/1 observations)"


def indicators(steps: pd.DataFrame) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per verdict: the 0/1 indicators in log order and the (0-based) episode position of each."""
    i = steps["intervene"].to_numpy(dtype=int)
    cn = steps["violation_novice"].to_numpy(dtype=int)
    ch = steps["violation_human"].to_numpy(dtype=int)
    ep = steps["episode"].to_numpy()
    position = np.r_[0, np.cumsum(ep[1:] != ep[:-1])] if ep.size else np.zeros(0, dtype=int)
    on, viol = i == 1, cn == 1
    return {"kappa_conditional": ((1 - i)[viol].astype(float), position[viol]),
            "epsilon_in_control": (ch[on].astype(float), position[on])}


def clopper_pearson(k: int, n: int, confidence: float) -> tuple[float, float]:
    """The exact binomial interval at 1 − 2α (each end one-sided at ``confidence``), or NaNs for n = 0."""
    return intervals.clopper_pearson(k, n, 2.0 * confidence - 1.0)


def rate_test(x: np.ndarray, episode: np.ndarray, theta: float, confidence: float, name: str) -> Verdict:
    """The per-step test of ``mean x <= theta`` for 0/1 ``x``; the margin is θ − rate."""
    seq = sequence(x, lo=0.0, hi=1.0, theta0=theta, alpha=1.0 - confidence, binary=True)
    n = int(x.size)
    rate = Estimate(float(x.mean()) if n else math.nan, seq.lower if n else math.nan, seq.upper if n else math.nan)
    at = seq.decided_at
    return Verdict(decide(seq), Estimate(theta - rate.value, theta - rate.high, theta - rate.low), confidence, {
        "hypothesis": HYPOTHESES[name], "rate": rate, "n_steps": n, "decided_at_step": at,
        "decided_at": None if at is None else int(episode[at - 1]) + 1,
        "clopper_pearson": list(clopper_pearson(int(x.sum()), n, confidence)),
        "method": METHOD, "side": SIDE})


def conditional_verdicts(steps: pd.DataFrame, *, kappa: float, epsilon: float,
                         confidence: float) -> dict[str, Verdict]:
    """``kappa_conditional`` and ``epsilon_in_control`` on a validated step log (``decided_at``: the
    episode count at which the verdict was reached)."""
    theta = {"kappa_conditional": kappa, "epsilon_in_control": epsilon}
    return {name: rate_test(x, ep, theta[name], confidence, name) for name, (x, ep) in indicators(steps).items()}
