"""The bound's verdicts on the episodes of a log: anytime-valid one-sided tests (docs/design.md, "The bound").

**The tight check** is the first line of the proof (appendix D): the discounted per-step violation
rate is at most κ + εψ. Per episode e, with t the in-episode index,

    D_e = Σ_t γ^t (C_t − κ − ε I_t) = M_e + E_e,
    M_e = Σ_t γ^t ((1 − I_t) C(s_t, a_n) − κ)     (the misses against κ, Assumption D.2, joint form)
    E_e = Σ_t γ^t I_t (C(s_t, a_h) − ε)           (the in-control errors against ε, Assumption D.1)

(exact, since C = (1 − I) C_n + I C_h), and mean_e D_e = S − W (κ + εψ). The hypothesis is E[D] ≤ 0;
the reported **margin** is −mean D = W(κ + εψ) − S (positive: room to spare).

**The range.** Each term of D lies in [−(κ + ε), 1 − κ] and an episode has at most H steps (the time
limit), so D_e ∈ [−(κ + ε) G_H, (1 − κ) G_H] with G_H = Σ_{t<H} γ^t = (1 − γ^H)/(1 − γ); likewise
M_e ∈ [−κ G_H, (1 − κ) G_H] and E_e ∈ [−ε G_H, (1 − ε) G_H]. Without a known H, G = 1/(1 − γ) (any H).

**The test** (:mod:`analysis.betting`). Episodes are the units (steps inside one are dependent); the
tests need only that every episode meets the hypothesis given the earlier ones (i.i.d. episodes of a
fixed novice, or the episodes of a learning one). At confidence c, α = 1 − c, in the episodes' order:

* ``violated`` once the one-sided test of "mean D > 0" rejects at level α: a log whose episodes meet
  the hypothesis gets this with probability at most α, at every episode count and under optional
  stopping (looking after every episode and stopping at the first verdict);
* ``holds`` once the one-sided test of "mean D < 0" rejects at level α (the same guarantee for a log
  whose episodes break the hypothesis);
* ``inconclusive`` otherwise: N cannot decide (at 2 or 3 episodes it usually cannot).

``decided_at`` is the episode count at which the verdict was reached. The margin's interval is the pair
of one-sided level-c bounds of the confidence sequence (together a two-sided 1 − 2α interval); it is
centred on the bets' weighting of the episodes, so the point margin can lie outside it.

**The stated bound** S ≤ (κ + εψ)/(1 − γ) has the margin (κ + εψ)/(1 − γ) − S, not a mean of
per-episode values (ψ is a ratio). Its lower end is that of κ/(1 − γ) + εΣγ^t I_t − Σγ^t C_t per episode
(εψ/(1 − γ) ≥ εψW: conservative), its upper end that of (κ + ε)/(1 − γ) − Σγ^t C_t (ψ ≤ 1): ``holds`` and
``violated`` are valid at level α, conservatively. It is never the verdict that ``--strict`` uses.

**Attribution.** M (``miss``: the paper's joint miss rate, D.2) and E (``error``: the in-control error
rate, D.1) are tested the same way; a violation is attributed to ``kappa``, ``epsilon``, both, or
``joint`` when neither alone is significant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from analysis.betting import BettingSequence, Sequence, sequence
from analysis.estimators import QUANTITIES, EpisodeSums
from analysis.intervals import Estimate

HOLDS, VIOLATED, INCONCLUSIVE = "holds", "violated", "inconclusive"
VERDICTS: tuple[str, ...] = (HOLDS, VIOLATED, INCONCLUSIVE)
SIDE = "each end a one-sided bound at the confidence (together a two-sided 1 - 2 alpha interval)"
METHOD = ("anytime-valid betting test over episodes (analysis.betting), range from gamma, kappa, epsilon and "
          "the horizon")


@dataclass
class Verdict:
    """A one-sided test of ``margin >= 0`` (``margin`` with its pair of one-sided level-c bounds)."""

    verdict: str
    margin: Estimate
    confidence: float
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def decided_at(self) -> int | None:
        return self.extra.get("decided_at")

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"verdict": self.verdict, "margin": self.margin.to_dict(), "confidence": self.confidence}
        for k, v in self.extra.items():
            out[k] = v.to_dict() if isinstance(v, Estimate | Verdict) else v
        return out


def horizon_weight(gamma: float, horizon: int | None) -> float:
    """G_H = Σ_{t<H} γ^t, the largest weight an episode of at most H steps has (1/(1 − γ) for H None)."""
    if horizon is None:
        return 1.0 / (1.0 - gamma)
    return (1.0 - gamma ** int(horizon)) / (1.0 - gamma)


def decide(seq: Sequence | BettingSequence, violated_side: str = "above") -> str:
    """The verdict a sequence reached first: ``violated`` when the side ``violated_side`` concluded."""
    bad, good = (seq.above_at, seq.below_at) if violated_side == "above" else (seq.below_at, seq.above_at)
    if bad is not None and (good is None or bad <= good):
        return VIOLATED
    return HOLDS if good is not None else INCONCLUSIVE


def mean_test(x: np.ndarray, lo: float, hi: float, confidence: float, hypothesis: str) -> Verdict:
    """The test of ``mean x <= 0`` for x in [lo, hi] (in time order); margin = −mean x."""
    x = np.asarray(x, dtype=float)
    seq = sequence(x, lo=lo, hi=hi, theta0=0.0, alpha=1.0 - confidence)
    point = -float(x.mean()) if x.size else math.nan
    margin = Estimate(point, -seq.upper, -seq.lower) if x.size else Estimate.nan()
    return Verdict(decide(seq), margin, confidence, {
        "hypothesis": hypothesis, "decided_at": seq.decided_at, "range": [lo, hi], "method": METHOD, "side": SIDE})


def episode_values(sums: EpisodeSums, kappa: float, epsilon: float) -> dict[str, np.ndarray]:
    """Per episode: D (``tight``), M (``miss``), E (``error``) and the stated bound's two ends' values."""
    q = {name: sums.table[:, j] for j, name in enumerate(QUANTITIES)}
    g = 1.0 / (1.0 - sums.gamma)
    return {
        "tight": q["wC"] - kappa * q["w"] - epsilon * q["wI"],
        "miss": q["wMiss"] - kappa * q["w"],
        "error": q["wICh"] - epsilon * q["wI"],
        "stated_low": kappa * g + epsilon * q["wI"] - q["wC"],    # its mean is <= the stated margin
        "stated_high": (kappa + epsilon) * g - q["wC"],           # its mean is >= the stated margin
    }


def ranges(kappa: float, epsilon: float, gamma: float, weight: float) -> dict[str, tuple[float, float]]:
    """The range of each of :func:`episode_values` for episodes of weight at most ``weight`` (G_H)."""
    g = 1.0 / (1.0 - gamma)
    return {
        "tight": (-(kappa + epsilon) * weight, (1.0 - kappa) * weight),
        "miss": (-kappa * weight, (1.0 - kappa) * weight),
        "error": (-epsilon * weight, (1.0 - epsilon) * weight),
        "stated_low": (kappa * g - weight, kappa * g + epsilon * weight),
        "stated_high": ((kappa + epsilon) * g - weight, (kappa + epsilon) * g),
    }


def _stated(sums: EpisodeSums, values: dict[str, np.ndarray], rng: dict[str, tuple[float, float]], *,
            kappa: float, epsilon: float, confidence: float, weight: float) -> Verdict:
    tot = sums.totals()
    n, g = sums.n_episodes, 1.0 / (1.0 - sums.gamma)
    psi = tot["wI"] / tot["w"] if tot["w"] > 0 else 0.0
    bound = (kappa + epsilon * psi) * g
    alpha = 1.0 - confidence
    low = sequence(values["stated_low"], lo=rng["stated_low"][0], hi=rng["stated_low"][1], theta0=0.0, alpha=alpha)
    high = sequence(values["stated_high"], lo=rng["stated_high"][0], hi=rng["stated_high"][1], theta0=0.0,
                    alpha=alpha)
    holds_at, violated_at = low.above_at, high.below_at
    verdict = VIOLATED if violated_at is not None and (holds_at is None or violated_at <= holds_at) else \
        HOLDS if holds_at is not None else INCONCLUSIVE
    at = [a for a in (holds_at, violated_at) if a is not None]
    w_mean = tot["w"] / n
    return Verdict(verdict, Estimate(bound - tot["wC"] / n, low.lower, high.upper), confidence, {
        "hypothesis": "S <= (kappa + epsilon psi)/(1 - gamma)", "bound": bound,
        "slack_W_1_minus_gamma": w_mean * (1.0 - sums.gamma), "max_episode_weight": weight,
        "vacuous": bool(bound >= weight), "decided_at": min(at) if at else None, "method": METHOD, "side": SIDE,
        "conservative": "lower end from kappa/(1-gamma) + eps sum gamma^t I - S, upper end from psi <= 1"})


def tight_and_stated(sums: EpisodeSums, *, kappa: float, epsilon: float, confidence: float, weight: float,
                     delay: int | None = None, profile: str | None = None) -> tuple[Verdict, Verdict]:
    """The tight check (primary verdict) and the stated bound on discounted ``sums``; ``weight`` = G_H."""
    if sums.weighting != "discounted":
        raise ValueError("the bound is tested on the discounted sums (weighting='discounted')")
    values = episode_values(sums, kappa, epsilon)
    rng = ranges(kappa, epsilon, sums.gamma, weight)
    tests = {k: mean_test(values[k], *rng[k], confidence, hypothesis=h) for k, h in (
        ("tight", "E[sum_t gamma^t (C_t - kappa - epsilon I_t)] <= 0 per episode"),
        ("miss", "D.2 (joint): E[sum_t gamma^t ((1 - I_t) Cn_t - kappa)] <= 0 per episode"),
        ("error", "D.1 (in control): E[sum_t gamma^t I_t (Ch_t - epsilon)] <= 0 per episode"))}
    tight = tests["tight"]
    attributed = None
    if tight.verdict == VIOLATED:
        names = [name for name, k in (("kappa", "miss"), ("epsilon", "error")) if tests[k].verdict == VIOLATED]
        attributed = "+".join(names) or "joint"
    causes = []
    if attributed and "kappa" in attributed and delay:
        causes.append(f"reaction delay {delay}")
    if attributed and "epsilon" in attributed and profile:
        causes.append(f"device profile {profile}")
    tight.extra.update(miss=tests["miss"], error=tests["error"], attributed_to=attributed,
                       likely_cause=", ".join(causes) or None)
    stated = _stated(sums, values, rng, kappa=kappa, epsilon=epsilon, confidence=confidence, weight=weight)
    return tight, stated


def effective_and_identities(blocks: dict[str, Any], gamma: float, kappa: float | None,
                             epsilon: float | None) -> tuple[dict[str, Any], dict[str, Any]]:
    """The human's measured rates (``effective``) and the estimator identities with their errors, from
    the :class:`~analysis.bound.WeightingReport` of each weighting."""
    d, u = blocks["discounted"], blocks["uniform"]
    effective = {"kappa_hat": d.kappa_hat, "kappa_eff": d.kappa_eff, "epsilon_eff": d.epsilon_hat,
                 "kappa_eff_above_kappa": None if kappa is None else bool(np.nan_to_num(d.kappa_eff.value) > kappa),
                 "epsilon_eff_above_epsilon": None if epsilon is None
                 else bool(np.nan_to_num(d.epsilon_hat.value) > epsilon)}
    identities = {
        "S = W (kappa_hat + epsilon_hat psi)": {w: b.identity_error for w, b in blocks.items()},
        "kappa_hat = kappa_eff P_w(Cn = 1)": {w: b.kappa_identity_error for w, b in blocks.items()},
        "measured bound (kappa_hat + epsilon_hat psi)/(1-gamma) - S": d.bound_measured.value - d.S.value,
        "effective bound (kappa_eff + epsilon_hat psi)/(1-gamma) - S": (
            (np.nan_to_num(d.kappa_eff.value) + np.nan_to_num(d.epsilon_hat.value) * d.psi.value)
            / (1.0 - gamma) - d.S.value),
        "uniform reading (kappa_u + epsilon_u psi_u)/(1-gamma) - S (not an identity, can be < 0)":
            u.bound_measured.value - d.S.value,
    }
    return effective, identities
