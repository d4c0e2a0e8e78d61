"""Check the intent-violation bound of PVP (appendix D) on a run's log.

The theorem::

    S = E_tau sum_t gamma^t C(s_t, a_t)  <=  (kappa + epsilon * psi) / (1 - gamma)

:func:`check` evaluates it under two weightings of the rates (see :mod:`analysis.estimators`):

* ``discounted`` (w_t = gamma^t, t the in-episode index) -- **the weighting the theorem is about**.
  Here ``S = W (kappa_hat + epsilon_hat psi)`` with ``W = mean_e sum_t gamma^t < 1/(1-gamma)``, so the
  bound from the measured rates, ``(kappa_hat + epsilon_hat psi)/(1-gamma)``, holds exactly on any log.
* ``uniform`` (w_t = 1) -- the rates as plain per-step frequencies, i.e. reading "s ~ P_pi_b" as the
  state-visitation frequency of the log. The block's ``S`` and ``W`` are the uniform ones
  (``S`` = mean episode sum of C, ``W`` = mean episode length) and the identity
  ``S_u = W_u (kappa_u + epsilon_u psi_u)`` is again exact -- an equality, nothing to check. The
  *inequality* the paper's statement makes under this reading is
  ``S_discounted <= (kappa_u + epsilon_u psi_u)/(1-gamma)``: the left-hand side stays the discounted S
  of the theorem (field ``lhs``), only the rates change. That one can fail: violations early in long
  episodes weigh up to 1 in S but only 1/length in a uniform rate.

Bounds in each block, all compared with ``lhs`` (= the discounted S):

* ``bound_measured`` = ``rate / (1-gamma)``, rate = kappa_hat + epsilon_hat psi of the block;
* ``bound_params``   = ``(kappa + epsilon psi) / (1-gamma)``: the human's own kappa and epsilon
  (from the config or the arguments), psi measured;
* ``bound_eff``      = ``(kappa_eff + epsilon psi) / (1-gamma)``: kappa replaced by the effective
  miss rate P(I=0 | Cn=1), which counts the misses a reaction delay adds. Since
  kappa_hat = kappa_eff P(Cn=1) <= kappa_eff, this bound holds whenever the human's errors while in
  control are at most epsilon.

Decision rules:

* ``holds_measured``: point values, ``lhs <= bound_measured`` (relative tolerance 1e-9 for rounding).
  It is a statement about the log's own empirical distribution, so no interval is involved.
* ``holds_params`` / ``holds_eff``: ``lhs.low <= bound.high``, both ends of two-sided intervals at
  level ``confidence``. If the true S is at most the true bound, a failure needs S's lower end above
  the true S or the bound's upper end below the true bound, each of probability (1-confidence)/2, so
  a human that satisfies the assumptions fails with probability at most 1 - confidence. ``None``
  when the bound is unknown (no epsilon/kappa) or no interval exists (fewer than 2 episodes).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from analysis.estimators import (
    STATISTICS,
    WEIGHTINGS,
    Estimate,
    binomial_intervals,
    bootstrap_ratios,
    check_confidence,
    episode_sums,
    percentile_interval,
    ratios,
)
from analysis.runs import (
    Run,
    check_gamma,
    check_probability,
    drop_incomplete_last,
    json_safe,
    load_run,
    validate_steps,
)

NOTE = (
    "The theorem (PVP, appendix D) is about the discounted weighting: S = mean over episodes of "
    "sum_t gamma^t C(s_t,a_t) <= (kappa + epsilon*psi)/(1-gamma) with the rates weighted by gamma^t "
    "(t = step index inside the episode). The 'uniform' block weights every step equally; its "
    "bounds are compared with the same discounted S (field lhs) and may fail."
)
_REL_TOL = 1e-9
FEW_EPISODES = 10


def _leq(a: float, b: float) -> bool:
    return a <= b + _REL_TOL * max(abs(a), abs(b)) + 1e-15


@dataclass
class WeightingReport:
    """The estimates, bounds and verdicts under one weighting (see the module docstring).

    ``S``, ``W`` and the rates use this block's weighting; ``lhs`` is always the discounted S (the
    theorem's left-hand side) that the three bounds are compared with. ``identity_error`` is the
    relative error of ``S = W (kappa_hat + epsilon_hat psi)`` (0 up to rounding on a valid log).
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
    holds_measured: bool
    holds_params: bool | None
    holds_eff: bool | None
    identity_error: float

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for name, value in self.__dict__.items():
            out[name] = value.to_dict() if isinstance(value, Estimate) else json_safe(value)
        return out


@dataclass
class BoundReport:
    """The result of :func:`check`: one :class:`WeightingReport` per weighting, plus context."""

    source: str
    gamma: float
    confidence: float
    interval: str
    epsilon: float | None
    kappa: float | None
    delay: int | None
    n_episodes: int
    n_steps: int
    dropped_incomplete_episode: bool
    discounted: WeightingReport
    uniform: WeightingReport
    run: dict[str, Any] = field(default_factory=dict)
    note: str = NOTE
    notes: list[str] = field(default_factory=list)

    def __getitem__(self, weighting: str) -> WeightingReport:
        if weighting not in WEIGHTINGS:
            raise KeyError(weighting)
        return getattr(self, weighting)

    def to_dict(self) -> dict[str, Any]:
        """A strict-JSON-able dict (NaN becomes None)."""
        out = {k: json_safe(v) for k, v in self.__dict__.items() if k not in WEIGHTINGS}
        for w in WEIGHTINGS:
            out[w] = self[w].to_dict()
        return out


def _interval_of(samples: np.ndarray | None, value: float, confidence: float) -> Estimate:
    if samples is None:
        return Estimate(float(value), np.nan, np.nan)
    return percentile_interval(samples, value, confidence)


def _scaled(e: Estimate, scale: float, offset: float = 0.0) -> Estimate:
    return Estimate(offset + e.value * scale, offset + e.low * scale, offset + e.high * scale)


def _holds(lhs: Estimate, bound: Estimate) -> bool | None:
    if not (math.isfinite(lhs.low) and math.isfinite(bound.high)):
        return None
    return _leq(lhs.low, bound.high)


def _block(weighting: str, gamma: float, point: dict[str, float], boot: dict[str, np.ndarray] | None,
           binom: dict[str, Estimate] | None, lhs: Estimate, epsilon: float | None, kappa: float | None,
           confidence: float) -> WeightingReport:
    est = {k: _interval_of(None if boot is None else boot[k], point[k], confidence) for k in STATISTICS}
    if binom:
        est.update(binom)
    g = 1.0 / (1.0 - gamma)
    bound_measured = _scaled(est["rate"], g)
    psi = est["psi"]
    bound_params = Estimate.nan()
    bound_eff = Estimate.nan()
    if epsilon is not None and kappa is not None:
        bound_params = Estimate(*((kappa + epsilon * p) * g for p in (psi.value, psi.low, psi.high)))
    if epsilon is not None:
        # no novice violation at all means no miss: the kappa_eff term is then 0
        ke = est["kappa_eff"]
        value = (np.nan_to_num(ke.value) + epsilon * psi.value) * g
        if binom:
            bound_eff = Estimate(value, (np.nan_to_num(ke.low) + epsilon * psi.low) * g,
                                 (np.nan_to_num(ke.high) + epsilon * psi.high) * g)
        elif boot is not None:
            samples = (np.nan_to_num(boot["kappa_eff"]) + epsilon * boot["psi"]) * g
            bound_eff = percentile_interval(samples, value, confidence)
        else:
            bound_eff = Estimate(value, np.nan, np.nan)
    # S = W (kappa_hat + epsilon_hat psi); the epsilon term is 0 when nobody intervened
    s, w = point["S"], point["W"]
    r = point["kappa_hat"] + (point["epsilon_hat"] * point["psi"] if point["psi"] > 0 else 0.0)
    identity_error = abs(s - w * r) / abs(s) if s != 0 else abs(w * r)
    return WeightingReport(
        weighting=weighting,
        gamma=gamma,
        **{k: est[k] for k in STATISTICS},
        lhs=lhs,
        bound_measured=bound_measured,
        bound_params=bound_params,
        bound_eff=bound_eff,
        holds_measured=_leq(lhs.value, bound_measured.value),
        holds_params=_holds(lhs, bound_params),
        holds_eff=_holds(lhs, bound_eff),
        identity_error=float(identity_error),
    )


def _resolve(source: Any, gamma: float | None, epsilon: float | None, kappa: float | None,
             notes: list[str]) -> tuple[pd.DataFrame, str, float, float | None, float | None, Any, dict]:
    """The step log and the parameters, from a run directory / Run or a DataFrame plus arguments."""
    if isinstance(source, pd.DataFrame):
        if gamma is None:
            raise ValueError("gamma is required when checking a DataFrame (no config to read it from)")
        return source, "<DataFrame>", check_gamma(gamma), epsilon, kappa, None, {}
    if not isinstance(source, Run | str | os.PathLike):
        raise TypeError(f"check() expects a run directory, a Run or a DataFrame, got {type(source).__name__}")
    run = source if isinstance(source, Run) else load_run(source)
    human = run.human
    kind = human.get("kind", "simulated")
    if gamma is None:
        gamma = run.gamma
    if kind == "simulated":
        epsilon = human.get("epsilon") if epsilon is None else epsilon
        kappa = human.get("kappa") if kappa is None else kappa
    elif epsilon is None or kappa is None:
        notes.append(f"human kind is {kind!r}: its epsilon/kappa are unknown unless passed to check()")
    delay = human.get("delay")
    info = {k: run.config.get(k) for k in ("task", "algo", "seed", "steps") if k in run.config}
    info.update({f"human_{k}": v for k, v in human.items() if not isinstance(v, dict | list)})
    return run.steps, str(run.path), check_gamma(gamma), epsilon, kappa, delay, info


def check(source: str | os.PathLike[str] | Run | pd.DataFrame, *, gamma: float | None = None,
          epsilon: float | None = None, kappa: float | None = None, confidence: float = 0.99,
          interval: str = "bootstrap", n_resamples: int = 2000, seed: int = 0,
          incomplete: str = "drop") -> BoundReport:
    """Check the bound on a run directory (or :class:`~analysis.runs.Run`, or a steps DataFrame).

    Args:
        source: a run directory, a loaded Run, or a steps.csv-shaped DataFrame.
        gamma: the discount; default: ``[learner].gamma`` of the config (0.99 if absent). Required for
            a DataFrame. Must lie in (0, 1).
        epsilon, kappa: the human's parameters for ``bound_params``; default: ``[human]`` of the config
            when the human is simulated. Without them ``bound_params`` and ``holds_params`` are None.
        confidence: two-sided level of every interval (see the module docstring for the decision rule).
        interval: ``"bootstrap"`` (episode bootstrap, default) or ``"binomial"`` for the rates
            (see :mod:`analysis.estimators`).
        n_resamples, seed: the bootstrap's size and seed (reports are reproducible).
        incomplete: ``"drop"`` (default) drops a last episode the run stopped inside of; ``"keep"``
            keeps it as a prefix.
    """
    confidence = check_confidence(confidence)
    if interval not in ("bootstrap", "binomial"):
        raise ValueError(f"interval must be 'bootstrap' or 'binomial', got {interval!r}")
    if incomplete not in ("drop", "keep"):
        raise ValueError(f"incomplete must be 'drop' or 'keep', got {incomplete!r}")
    notes: list[str] = []
    steps, name, gamma, epsilon, kappa, delay, info = _resolve(source, gamma, epsilon, kappa, notes)
    epsilon = None if epsilon is None else check_probability(epsilon, "epsilon")
    kappa = None if kappa is None else check_probability(kappa, "kappa")
    steps = validate_steps(steps, source=name)
    dropped = False
    if incomplete == "drop":
        steps, dropped = drop_incomplete_last(steps)
        if dropped:
            notes.append("the last episode was incomplete (run stopped inside it) and was dropped")
    sums = {w: episode_sums(steps, gamma=gamma, weighting=w, validate=False) for w in WEIGHTINGS}
    n_episodes = sums["discounted"].n_episodes
    points = {w: {k: float(v) for k, v in ratios(s.totals(), n_episodes).items()} for w, s in sums.items()}
    boots: dict[str, dict[str, np.ndarray] | None] = dict.fromkeys(WEIGHTINGS)
    if n_episodes >= 2:
        replicates = bootstrap_ratios([sums[w] for w in WEIGHTINGS], n_resamples=n_resamples, seed=seed)
        boots = dict(zip(WEIGHTINGS, replicates, strict=True))
    else:
        notes.append("fewer than 2 episodes: no interval, holds_params/holds_eff are None")
    if 2 <= n_episodes < FEW_EPISODES:
        notes.append(f"only {n_episodes} episodes: the bootstrap intervals are rough")
    binoms = {w: binomial_intervals(steps, gamma=gamma, weighting=w, confidence=confidence)
              if interval == "binomial" else None for w in WEIGHTINGS}
    d_boot = boots["discounted"]
    lhs = _interval_of(None if d_boot is None else d_boot["S"], points["discounted"]["S"], confidence)
    blocks = {w: _block(w, gamma, points[w], boots[w], binoms[w], lhs, epsilon, kappa, confidence)
              for w in WEIGHTINGS}
    if delay:
        notes.append(
            f"delay = {delay} > 0: reaction delay adds misses that kappa does not count; compare "
            "bound_eff (kappa_eff in place of kappa) with bound_params"
        )
    if not math.isfinite(points["discounted"]["epsilon_hat"]):
        notes.append("no step with intervene = 1: epsilon_hat is undefined (its term epsilon_hat*psi is 0)")
    return BoundReport(
        source=name, gamma=gamma, confidence=confidence, interval=interval, epsilon=epsilon, kappa=kappa,
        delay=delay, n_episodes=n_episodes, n_steps=len(steps), dropped_incomplete_episode=dropped,
        discounted=blocks["discounted"], uniform=blocks["uniform"], run=info, notes=notes,
    )


def reports_frame(reports: list[BoundReport]) -> pd.DataFrame:
    """One row per report: context columns and ``{weighting}_{field}[_low|_high]`` for every estimate."""
    rows = []
    for rep in reports:
        row: dict[str, Any] = {"source": rep.source, "name": Path(rep.source).name, "gamma": rep.gamma,
                               "epsilon": rep.epsilon, "kappa": rep.kappa, "delay": rep.delay,
                               "n_episodes": rep.n_episodes, "n_steps": rep.n_steps}
        row.update({k: v for k, v in rep.run.items() if k not in row})
        for w in WEIGHTINGS:
            for key, value in rep[w].__dict__.items():
                if isinstance(value, Estimate):
                    row[f"{w}_{key}"] = value.value
                    row[f"{w}_{key}_low"] = value.low
                    row[f"{w}_{key}_high"] = value.high
                elif key not in ("weighting", "gamma"):
                    row[f"{w}_{key}"] = value
        rows.append(row)
    return pd.DataFrame(rows)
