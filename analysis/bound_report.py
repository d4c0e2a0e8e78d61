"""What :func:`analysis.bound.check` returns: :class:`BoundReport` (the verdicts, the estimates under each
weighting, the identities), its :class:`WeightingReport` blocks, and the texts that state what each verdict
tests (:data:`NOTE`, :data:`FAILED`) and the level and side of each kind of interval (:data:`INTERVALS`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from analysis.estimators import WEIGHTINGS, Estimate
from analysis.runs import json_safe
from analysis.verdicts import Verdict

NOTE = (
    "Verdict = 'tight': per episode D = sum_t gamma^t (C_t - kappa - epsilon*I_t), the proof's first line "
    "(PVP appendix D); E[D] <= 0 tested one-sided over the episodes by an anytime-valid betting test (false "
    "verdicts at most alpha = 1 - confidence per side, at every episode count); margin = -mean D = "
    "W(kappa + epsilon*psi) - S. 'conditional': P(I=0 | Cn=1) <= kappa and P(Ch=1 | I=1) <= epsilon tested "
    "per step (the simulated human's model). 'stated' = the theorem's S <= (kappa + epsilon*psi)/(1-gamma), "
    "slack factor W(1-gamma). 'identities' are algebra (true on any log), shown with their error."
)
INTERVALS = {
    "verdict margins and conditional rates": "each end a one-sided bound at the confidence (together a "
                                             "two-sided 1 - 2 alpha interval), anytime-valid",
    "estimates (discounted, uniform, effective)": "two-sided at the confidence, approximate (percentile "
                                                  "episode bootstrap, or binomial with interval='binomial')",
    "clopper_pearson": "exact binomial, each end one-sided at the confidence; valid for independent draws "
                       "with their number fixed in advance only",
}
FAILED = {
    "tight": "the proof's first line: E[sum_t gamma^t (C_t - kappa - epsilon I_t)] <= 0 per episode",
    "miss": "D.2, joint form: E[(1 - I) Cn] <= kappa (episode-level)",
    "error": "D.1 in control: E[I Ch] <= epsilon E[I] (episode-level)",
    "kappa_conditional": "the conditional miss rate P(I = 0 | Cn = 1) <= kappa (per step)",
    "epsilon_in_control": "the in-control error rate P(Ch = 1 | I = 1) <= epsilon (per step)",
    "stated": "the stated bound S <= (kappa + epsilon psi)/(1 - gamma)",
}


@dataclass
class WeightingReport:
    """The estimates under one weighting; numbers only, no verdict.

    ``bound_measured`` = (κ̂ + ε̂ψ)/(1 − γ) and ``bound_eff`` = (κ_eff + εψ)/(1 − γ) from this block's
    rates, ``bound_params`` = (κ + εψ)/(1 − γ); ``lhs`` is always the discounted S (the theorem's left side).
    """

    weighting: str
    gamma: float
    S: Estimate
    W: Estimate
    psi: Estimate
    kappa_hat: Estimate
    epsilon_hat: Estimate
    kappa_eff: Estimate
    rate: Estimate
    lhs: Estimate
    bound_measured: Estimate
    bound_params: Estimate
    bound_eff: Estimate
    identity_error: float
    kappa_identity_error: float

    def to_dict(self) -> dict[str, Any]:
        return {k: v.to_dict() if isinstance(v, Estimate) else json_safe(v) for k, v in self.__dict__.items()}


@dataclass
class BoundReport:
    """The result of :func:`check` (see the module docstring)."""

    source: str
    gamma: float
    confidence: float
    interval: str
    epsilon: float | None
    kappa: float | None
    delay: int | None
    profile: str | None
    n_episodes: int
    n_steps: int
    dropped_incomplete_episode: bool
    horizon: int | None
    horizon_source: str
    tight: Verdict | None
    stated: Verdict | None
    conditional: dict[str, Verdict] | None
    failed: dict[str, str]
    effective: dict[str, Any]
    identities: dict[str, Any]
    discounted: WeightingReport
    uniform: WeightingReport
    run: dict[str, Any] = field(default_factory=dict)
    note: str = NOTE
    intervals: dict[str, str] = field(default_factory=lambda: dict(INTERVALS))
    notes: list[str] = field(default_factory=list)

    def __getitem__(self, weighting: str) -> WeightingReport:
        if weighting not in WEIGHTINGS:
            raise KeyError(weighting)
        return getattr(self, weighting)

    @property
    def verdict(self) -> str | None:
        """The primary verdict (``tight``), or None without κ and ε."""
        return None if self.tight is None else self.tight.verdict

    def to_dict(self) -> dict[str, Any]:
        """A strict-JSON-able dict (NaN becomes None) holding every number and both verdicts."""
        out: dict[str, Any] = {}
        for k, v in self.__dict__.items():
            if isinstance(v, WeightingReport | Verdict):
                out[k] = v.to_dict()
            elif isinstance(v, dict):
                out[k] = json_safe({kk: vv.to_dict() if isinstance(vv, Estimate | Verdict) else vv
                                    for kk, vv in v.items()})
            else:
                out[k] = json_safe(v)
        return out
