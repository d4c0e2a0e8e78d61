"""One-sided tests of the bound on the episodes of a log (docs/design.md, "The bound").

**The tight check** is the first line of the proof (appendix D): the discounted per-step violation
rate is at most κ + εψ. Per episode e, with t the in-episode index,

    D_e = Σ_t γ^t (C_t − κ − ε I_t) = M_e + E_e,
    M_e = Σ_t γ^t ((1 − I_t) C(s_t, a_n) − κ)     (the misses against κ, Assumption D.2)
    E_e = Σ_t γ^t I_t (C(s_t, a_h) − ε)           (the in-control errors against ε, Assumption D.1)

(exact, since C = (1 − I) C_n + I C_h), and mean_e D_e = S − W (κ + εψ). The hypothesis is
E[D] ≤ 0. The reported **margin** is −mean D = W(κ + εψ) − S: positive means room to spare.

**The stated bound** is the theorem's S ≤ (κ + εψ)/(1 − γ); its margin is (κ + εψ)/(1 − γ) − S. It
is the tight margin plus (κ + εψ)(1/(1 − γ) − W) ≥ 0, the slack of a finite episode, so it fails only
where the tight one fails by more than that slack.

**The test.** Episodes are the independent units (steps inside one are strongly dependent), so a
margin's distribution is taken from the episode bootstrap: the same seeded resamples as every other
interval of the report. At confidence c, with α = 1 − c,

* ``violated`` if the c-level upper confidence bound of the margin (its 1 − α resample quantile) is
  below 0: a log from a human that satisfies the assumptions gets this with probability about α;
* ``holds`` if the c-level lower confidence bound (the α quantile) is at least 0;
* ``inconclusive`` otherwise (the interval [α, 1 − α] straddles 0), or with fewer than 2 episodes.

The interval reported is that pair of one-sided bounds (a two-sided 1 − 2α interval). A margin that is
0 on every episode (a perfect human, κ = ε = 0) is ``holds``. Under the assumptions the D_e of a
training run are not identically distributed (the novice learns), but each has conditional mean ≤ 0
given the past, and the bootstrap variance then includes the spread of those means (conservative).

**Attribution.** M and E are tested the same way. A violation is attributed to ``kappa`` when the
upper bound of −mean M is below 0 (the joint miss rate κ̂ exceeds κ; a reaction delay does this: κ_eff
says by how much), to ``epsilon`` when that of −mean E is (the in-control error rate ε̂ = ε_eff exceeds
ε; a device profile does this), to both, or to ``joint`` when neither alone is significant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from analysis.estimators import QUANTITIES, EpisodeSums, Estimate, resample_counts

HOLDS, VIOLATED, INCONCLUSIVE = "holds", "violated", "inconclusive"
VERDICTS: tuple[str, ...] = (HOLDS, VIOLATED, INCONCLUSIVE)
_TOL = 1e-12


@dataclass
class Verdict:
    """A one-sided test of ``margin >= 0`` (``margin`` with its pair of c-level one-sided bounds)."""

    verdict: str
    margin: Estimate
    confidence: float
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"verdict": self.verdict, "margin": self.margin.to_dict(), "confidence": self.confidence}
        for k, v in self.extra.items():
            out[k] = v.to_dict() if isinstance(v, Estimate | Verdict) else v
        return out


def one_sided(value: float, samples: np.ndarray | None, confidence: float) -> tuple[str, Estimate]:
    """The verdict on ``margin >= 0`` and the margin's interval of one-sided ``confidence`` bounds."""
    if samples is None or not math.isfinite(value):
        return INCONCLUSIVE, Estimate(float(value), np.nan, np.nan)
    samples = np.asarray(samples, dtype=float)
    samples = samples[np.isfinite(samples)]
    if samples.size == 0:
        return INCONCLUSIVE, Estimate(float(value), np.nan, np.nan)
    alpha = 1.0 - confidence
    low, high = (float(q) for q in np.quantile(samples, [alpha, 1.0 - alpha]))
    low, high = min(low, value), max(high, value)
    scale = _TOL * max(1.0, abs(low), abs(high))
    if high < -scale:
        verdict = VIOLATED
    elif low >= -scale:
        verdict = HOLDS
    else:
        verdict = INCONCLUSIVE
    return verdict, Estimate(float(value), low, high)


def bootstrap_totals(sums: EpisodeSums, *, n_resamples: int, seed: int) -> np.ndarray:
    """``(n_resamples, len(QUANTITIES))`` resampled totals (the resamples of :func:`bootstrap_ratios`)."""
    return np.concatenate([c @ sums.table for c in resample_counts(sums.n_episodes, n_resamples, seed)], axis=0)


def _margins(tot: dict[str, Any], n: int, kappa: float, epsilon: float, gamma: float) -> dict[str, Any]:
    """Margins from (resampled) totals of the discounted sums over ``n`` episodes."""
    w, wi = tot["w"], tot["wI"]
    psi = np.divide(wi, w, out=np.zeros_like(np.asarray(w, dtype=float)), where=np.asarray(w) > 0)
    s = tot["wC"] / n
    return {
        "tight": (kappa * w + epsilon * wi - tot["wC"]) / n,
        "miss": (kappa * w - tot["wMiss"]) / n,
        "error": (epsilon * wi - tot["wICh"]) / n,
        "stated": (kappa + epsilon * psi) / (1.0 - gamma) - s,
        "slack": (w / n) * (1.0 - gamma),
    }


def max_episode_weight(lengths: np.ndarray, truncated_lengths: np.ndarray, gamma: float) -> tuple[float, int]:
    """The largest Σ_{t<T} γ^t an episode can reach, and the T used: the time limit (the length of a
    truncated episode) when the log shows one, else the longest episode of the log."""
    horizon = int(truncated_lengths.max()) if truncated_lengths.size else int(lengths.max())
    return (1.0 - gamma**horizon) / (1.0 - gamma), horizon


def tight_and_stated(sums: EpisodeSums, *, kappa: float, epsilon: float, confidence: float,
                     n_resamples: int, seed: int, max_weight: float, delay: int | None = None,
                     profile: str | None = None) -> tuple[Verdict, Verdict]:
    """The tight check (primary verdict) and the stated bound (second line) on discounted ``sums``."""
    if sums.weighting != "discounted":
        raise ValueError("the bound is tested on the discounted sums (weighting='discounted')")
    n, gamma = sums.n_episodes, sums.gamma
    point = _margins(sums.totals(), n, kappa, epsilon, gamma)
    boot = None
    if n >= 2:
        tot = bootstrap_totals(sums, n_resamples=n_resamples, seed=seed)
        boot = _margins({q: tot[:, j] for j, q in enumerate(QUANTITIES)}, n, kappa, epsilon, gamma)
    tests = {k: one_sided(float(point[k]), None if boot is None else boot[k], confidence)
             for k in ("tight", "miss", "error", "stated")}
    slack = Estimate(float(point["slack"]), *((np.nan, np.nan) if boot is None else
                                            np.quantile(boot["slack"], [1 - confidence, confidence])))
    verdict, margin = tests["tight"]
    components = {k: Verdict(*tests[k], confidence) for k in ("miss", "error")}
    attributed = None
    if verdict == VIOLATED:
        names = [name for name, k in (("kappa", "miss"), ("epsilon", "error")) if tests[k][0] == VIOLATED]
        attributed = "+".join(names) or "joint"
    causes = []
    if attributed and "kappa" in attributed and delay:
        causes.append(f"reaction delay {delay}")
    if attributed and "epsilon" in attributed and profile:
        causes.append(f"device profile {profile}")
    tight = Verdict(verdict, margin, confidence, {
        "hypothesis": "E[sum_t gamma^t (C_t - kappa - epsilon I_t)] <= 0 per episode",
        "miss": components["miss"], "error": components["error"],
        "attributed_to": attributed, "likely_cause": ", ".join(causes) or None,
    })
    s_verdict, s_margin = tests["stated"]
    bound_value = float(s_margin.value + sums.totals()["wC"] / n)
    stated = Verdict(s_verdict, s_margin, confidence, {
        "hypothesis": "S <= (kappa + epsilon psi)/(1 - gamma)",
        "bound": bound_value,
        "slack_W_1_minus_gamma": slack,
        "max_episode_weight": max_weight,
        "vacuous": bool(bound_value >= max_weight),
    })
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
