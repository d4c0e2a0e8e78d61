"""Check the intent-violation bound of PVP (appendix D) on a run's log.

:func:`check` returns a :class:`BoundReport` with, in this order of importance:

* ``tight`` -- **the verdict**: the proof's first line, the discounted per-step violation rate is at
  most κ + εψ, tested one-sided on the episodes by an anytime-valid betting test (``holds`` /
  ``violated`` / ``inconclusive``; its error rates are at most α = 1 − confidence at every episode count
  and under optional stopping), with the margin W(κ + εψ) − S, its pair of one-sided bounds, the episode
  at which it was decided and, for a violation, whether the misses (κ, the joint form D.2) or the errors
  in control (ε, D.1) exceed the human's parameters. See :mod:`analysis.verdicts`.
* ``conditional`` -- the human's own rates tested per step: ``kappa_conditional``, P(I = 0 | C_n = 1) ≤ κ,
  and ``epsilon_in_control``, P(C_h = 1 | I = 1) ≤ ε, valid under the simulated human's model (each draw
  at most κ, ε given the past); see :mod:`analysis.conditional`. ``failed`` names every hypothesis
  found violated.
* ``stated`` -- the theorem as printed, S ≤ (κ + εψ)/(1 − γ), tested conservatively, with its slack
  factor W(1 − γ) and ``vacuous`` (the bound is at least G_H, the largest Σ_t γ^t an episode can reach,
  so no log could fail it).
* ``effective`` -- the human as measured: the joint miss rate κ̂, the effective miss rate
  κ_eff = P(I = 0 | C_n = 1) (a delay raises it above κ) and ε_eff = ε̂, the in-control error rate
  (a device profile raises it above ε: the oracle labels the profiled action, so ε̂ counts it).
* ``identities`` -- equalities of the estimator algebra, true on any log, with their numeric error:
  S = W(κ̂ + ε̂ψ) and κ̂ = κ_eff·P_w(C_n = 1); hence the "measured" bound (κ̂ + ε̂ψ)/(1 − γ) and the
  effective one (κ_eff + ε̂ψ)/(1 − γ) are above S by algebra. They are never reported as passing.
* ``discounted`` / ``uniform`` -- every estimate with its interval under the two weightings
  (:mod:`analysis.estimators`): two-sided at the confidence, approximate (episode bootstrap or binomial),
  descriptive only -- no verdict uses them. ``intervals`` says the level and side of each kind.

What a check reads (the log, γ, the human's parameters, the horizon H that sets the tests' range) and the
notes on a human outside the theorem's assumptions: :mod:`analysis.bound_inputs`.

The verdicts use the human's configured κ and ε (or the ones passed in); a real human's must be
passed. Without them ``tight``, ``stated`` and ``conditional`` are None. A simulated human whose actions
are sampled (``action_noise`` "gaussian" or "teacher") has no nominal ε: the noise, not ε, decides how
often its actions violate, so its ε is the measured ε̂ (discounted) unless one is passed. A fatigued,
lapsing, no-brake or density-rule human is outside the theorem's i.i.d. assumptions: its configured κ and
ε are the start values, and the report says so in ``notes`` (such a log can come out ``violated``).
"""

from __future__ import annotations

import math
import os

import numpy as np
import pandas as pd

from analysis.bound_inputs import NO_RECORD, RECORDED, imperfection_notes, read_source, resolve_horizon
from analysis.bound_report import FAILED, INTERVALS, NOTE, BoundReport, WeightingReport
from analysis.conditional import conditional_verdicts
from analysis.estimators import (
    STATISTICS,
    WEIGHTINGS,
    EpisodeSums,
    binomial_intervals,
    bootstrap_ratios,
    episode_sums,
    ratios,
)
from analysis.intervals import Estimate, check_confidence, percentile_interval
from analysis.runs import Run, drop_incomplete_last, validate_steps
from analysis.steps import drop_cut_episodes
from analysis.verdicts import VIOLATED, Verdict, effective_and_identities, horizon_weight, tight_and_stated
from runlog.checks import check_probability

__all__ = ["FAILED", "INTERVALS", "NOTE", "NO_RECORD", "RECORDED", "BoundReport", "WeightingReport", "check",
           "resolve_horizon"]


def _interval_of(samples: np.ndarray | None, value: float, confidence: float) -> Estimate:
    if samples is None:
        return Estimate(float(value), np.nan, np.nan)
    return percentile_interval(samples, value, confidence)


def _rel_error(a: float, b: float) -> float:
    if not (math.isfinite(a) and math.isfinite(b)):
        return 0.0 if a == b or not math.isfinite(b) else float("nan")
    return abs(a - b) / abs(a) if a != 0 else abs(b)


def _block(weighting: str, sums: EpisodeSums, point: dict[str, float], boot: dict[str, np.ndarray] | None,
           binom: dict[str, Estimate] | None, lhs: Estimate, epsilon: float | None, kappa: float | None,
           confidence: float) -> WeightingReport:
    est = {k: _interval_of(None if boot is None else boot[k], point[k], confidence) for k in STATISTICS}
    if binom:
        est.update(binom)
    g = 1.0 / (1.0 - sums.gamma)
    psi = est["psi"]
    bound_params = Estimate.nan()
    bound_eff = Estimate.nan()
    if epsilon is not None and kappa is not None:
        bound_params = Estimate(*((kappa + epsilon * p) * g for p in (psi.value, psi.low, psi.high)))
    if epsilon is not None:  # no novice violation means no miss: the kappa_eff term is then 0
        ke = est["kappa_eff"]
        bound_eff = Estimate(*((np.nan_to_num(k) + epsilon * p) * g
                               for k, p in ((ke.value, psi.value), (ke.low, psi.low), (ke.high, psi.high))))
    tot = sums.totals()
    eps_term = point["epsilon_hat"] * point["psi"] if point["psi"] > 0 else 0.0
    rho_n = tot["wCn"] / tot["w"] if tot["w"] > 0 else 0.0
    kappa_eff = point["kappa_eff"] if tot["wCn"] > 0 else 0.0
    return WeightingReport(
        weighting=weighting, gamma=sums.gamma, **{k: est[k] for k in STATISTICS}, lhs=lhs,
        bound_measured=Estimate(*(x * g for x in (est["rate"].value, est["rate"].low, est["rate"].high))),
        bound_params=bound_params, bound_eff=bound_eff,
        identity_error=_rel_error(point["S"], point["W"] * (point["kappa_hat"] + eps_term)),
        kappa_identity_error=_rel_error(point["kappa_hat"], kappa_eff * rho_n),
    )


def check(source: str | os.PathLike[str] | Run | pd.DataFrame, *, gamma: float | None = None,
          epsilon: float | None = None, kappa: float | None = None, confidence: float = 0.99,
          interval: str = "bootstrap", n_resamples: int = 2000, seed: int = 0,
          incomplete: str = "drop", delay: int | None = None, profile: str | None = None,
          horizon: int | None = None) -> BoundReport:
    """Check the bound on a run directory (or :class:`~analysis.runs.Run`, or a steps DataFrame).

    Args:
        source: a run directory, a loaded Run, or a steps.csv-shaped DataFrame.
        gamma: the discount; default: ``[learner].gamma`` of the config (0.99 if absent). Required for
            a DataFrame. Must lie in (0, 1).
        epsilon, kappa: the human's parameters the verdicts test; default: ``[human]`` of the config
            when the human is simulated (ε: the measured ε̂ for a human with ``action_noise``). Without
            them ``tight``, ``stated`` and ``conditional`` are None.
        confidence: c; every verdict's test is one-sided at level α = 1 − c per side, each end of a
            margin's interval a one-sided level-c bound; the estimates' intervals are two-sided at c.
        interval: ``"bootstrap"`` (episode bootstrap, default) or ``"binomial"`` for the estimates' rate
            intervals (see :mod:`analysis.estimators`); no verdict uses them.
        n_resamples, seed: the estimates' bootstrap size and seed (reports are reproducible).
        incomplete: ``"drop"`` (default) drops a last episode the run stopped inside of, and an earlier one a
            stop cut and the resumed run abandoned (as the run's bound monitor does); ``"keep"`` keeps them as
            prefixes.
        delay, profile: the human's, for the report's attribution (default: the config's).
        horizon: the time limit in steps, for the range of the per-episode values (see :mod:`analysis.bound_inputs`).
    """
    confidence = check_confidence(confidence)
    if interval not in ("bootstrap", "binomial"):
        raise ValueError(f"interval must be 'bootstrap' or 'binomial', got {interval!r}")
    if incomplete not in ("drop", "keep"):
        raise ValueError(f"incomplete must be 'drop' or 'keep', got {incomplete!r}")
    notes: list[str] = []
    epsilon_given = epsilon is not None
    steps, name, gamma, epsilon, kappa, cfg_delay, cfg_profile, info = read_source(source, gamma, epsilon, kappa, notes)
    epsilon_measured = not epsilon_given and info.get("human_action_noise", "none") != "none" and \
        info.get("human_kind", "simulated") == "simulated"
    delay = cfg_delay if delay is None else delay
    profile = cfg_profile if profile is None else (profile or None)
    epsilon = None if epsilon is None else check_probability("epsilon", epsilon)
    kappa = None if kappa is None else check_probability("kappa", kappa)
    steps = validate_steps(steps, source=name)
    dropped = False
    if incomplete == "drop":
        steps, dropped = drop_incomplete_last(steps)
        if dropped:
            notes.append("the last episode was incomplete (run stopped inside it) and was dropped")
        steps, cut = drop_cut_episodes(steps)
        if cut:
            notes.append(f"episode(s) {', '.join(map(str, cut))} were cut by a stop and abandoned by the resumed run: "
                         "dropped, as the run's bound monitor never saw them")
    sums = {w: episode_sums(steps, gamma=gamma, weighting=w, validate=False) for w in WEIGHTINGS}
    n_episodes = sums["discounted"].n_episodes
    points = {w: {k: float(v) for k, v in ratios(s.totals(), n_episodes).items()} for w, s in sums.items()}
    boots: dict[str, dict[str, np.ndarray] | None] = dict.fromkeys(WEIGHTINGS)
    if n_episodes >= 2:
        replicates = bootstrap_ratios([sums[w] for w in WEIGHTINGS], n_resamples=n_resamples, seed=seed)
        boots = dict(zip(WEIGHTINGS, replicates, strict=True))
    else:
        notes.append("fewer than 2 episodes: the estimates have no bootstrap interval")
    if epsilon_measured:
        eps_hat = points["discounted"]["epsilon_hat"]
        epsilon = float(eps_hat) if math.isfinite(eps_hat) else 0.0
        notes.append(f"action_noise {info['human_action_noise']!r}: the human's actions are sampled, so epsilon is "
                     f"the measured epsilon_hat = {epsilon:.4g} (discounted), not a parameter; the verdicts "
                     "that use it are then not tests at a fixed level")
    binoms = {w: binomial_intervals(steps, gamma=gamma, weighting=w, confidence=confidence)
              if interval == "binomial" else None for w in WEIGHTINGS}
    d_boot = boots["discounted"]
    lhs = _interval_of(None if d_boot is None else d_boot["S"], points["discounted"]["S"], confidence)
    blocks = {w: _block(w, sums[w], points[w], boots[w], binoms[w], lhs, epsilon, kappa, confidence)
              for w in WEIGHTINGS}
    horizon, horizon_source = resolve_horizon(steps, sums["uniform"].table[:, 0], horizon,
                                              info.get("max_episode_steps"), run=not isinstance(source, pd.DataFrame))
    tight = stated = conditional = None
    if epsilon is not None and kappa is not None:
        tight, stated = tight_and_stated(sums["discounted"], kappa=kappa, epsilon=epsilon, confidence=confidence,
                                         weight=horizon_weight(gamma, horizon), delay=delay, profile=profile)
        stated.extra["horizon"] = horizon
        conditional = conditional_verdicts(steps, kappa=kappa, epsilon=epsilon, confidence=confidence)
    failed = _failed(tight, stated, conditional)
    effective, identities = effective_and_identities(blocks, gamma, kappa, epsilon)
    notes += imperfection_notes(info)
    if delay:
        notes.append(f"delay = {delay} > 0: a reaction delay adds misses that kappa does not count "
                     "(see effective.kappa_eff)")
    if profile:
        notes.append(f"profile {profile!r}: the oracle labels the profiled action, so its noise is in epsilon_eff")
    if not math.isfinite(points["discounted"]["epsilon_hat"]):
        notes.append("no step with intervene = 1: epsilon_hat is undefined (its term epsilon_hat*psi is 0)")
    return BoundReport(
        source=name, gamma=gamma, confidence=confidence, interval=interval, epsilon=epsilon, kappa=kappa,
        delay=delay, profile=profile, n_episodes=n_episodes, n_steps=len(steps), dropped_incomplete_episode=dropped,
        horizon=horizon, horizon_source=horizon_source, tight=tight, stated=stated, conditional=conditional,
        failed=failed, effective=effective, identities=identities,
        discounted=blocks["discounted"], uniform=blocks["uniform"], run=info, notes=notes,
    )


def _failed(tight: Verdict | None, stated: Verdict | None, conditional: dict[str, Verdict] | None) -> dict[str, str]:
    """Every hypothesis found violated, by name, with what it says."""
    if tight is None:
        return {}
    verdicts = {"tight": tight, "miss": tight.extra["miss"], "error": tight.extra["error"], **(conditional or {}),
                "stated": stated}
    return {k: FAILED[k] for k, v in verdicts.items() if v is not None and v.verdict == VIOLATED}
