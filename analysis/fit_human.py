"""``pvp-hitl fit-human RUN...``: the ``[human]`` table that best explains run logs, with intervals.

The logs of the runs are pooled (one human); x = step / (N − 1) is each row's place in its run of N steps
(``config.toml``'s ``steps``). Each parameter, in this order (estimators: :mod:`analysis.human_fit`):

1. **delay** — each takeover's gap from its triggering violation (:func:`~analysis.human_fit.delays`). A gap
   assumes the first violation was noticed, so κ > 0 lengthens some gaps; the most common gap is d while
   κ < 1/2. The run is cut into :data:`DELAY_BINS` bins of x, a line fitted to their modes (weighted by their
   gaps): ``delay`` and ``delay_end`` are its values at x = 0 and 1, rounded (no ramp where they are equal).
2. **kappa** — at delay 0, P(I = 0 | C_n = 1) over all violating steps (:func:`~analysis.human_fit.miss_rate`);
   with a delay, over the violating steps the human entered in control (I = 1 at the step before, same
   episode), where no pending takeover hides a draw. A ramp (``kappa_end``) when the change is significant.
3. **lapse_length** (delay 0 only) — L̂ (:func:`~analysis.human_fit.lapse_length`) when its interval lies
   above 1/(1 − κ̂), the mean run of i.i.d. misses; else 1 (i.i.d.).
4. **epsilon** — the in-control error rate, a ramp (``epsilon_end``) when its change is significant.
5. **action_sigma** (continuous logs) — 1.4826·MAD/√6 of the second differences a_{t+1} − 2a_t + a_{t−1} of
   a_h inside episodes, off the action bounds (i.i.d. noise of std σ gives them std √6·σ; a smooth expert
   adds little, its jumps are outliers the median ignores), with a block-bootstrap interval;
   ``action_noise = "gaussian"`` when the interval's low end exceeds :data:`NOISE_FLOOR`. The expert's own
   curvature adds to it (an upper estimate); :func:`~analysis.human_fit.noise_sigma` is exact where the
   expert's action is logged (an expert novice).
6. **no_brake** (continuous logs) — no human action has a negative component ``throttle_axis`` and some sit at 0.

Not fitted: ``release_after``, ``profile`` and ``takeover_rule`` (the density rule needs the expert's
distribution, which the log does not hold). "Significant": the interval at the confidence level excludes 0.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from analysis import human_fit as hf
from analysis.intervals import Estimate, check_confidence, clopper_pearson
from analysis.runs import Run, load_run
from runlog.atomic import write_text

NOISE_FLOOR = 0.005  # action_sigma below this is read as no noise (normalised action units)
DELAY_BINS = 8


@dataclass
class HumanFit:
    """The fitted ``[human]`` table (``values``), each fitted number's interval, and what was assumed."""

    values: dict[str, Any]
    intervals: dict[str, Estimate] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def to_toml(self, sources: list[str], confidence: float) -> str:
        """The table as TOML that ``pvp-hitl train --config`` reads, intervals as comments."""
        lines = [f"# pvp-hitl fit-human of {', '.join(sources)}; {confidence:.0%} intervals"]
        for name, est in self.intervals.items():
            lines.append(f"# {name}: {est.value:.4g} [{est.low:.4g}, {est.high:.4g}]")
        lines += [f"# {note}" for note in self.notes]
        lines.append("[human]")
        lines += [f"{k} = {_toml(v)}" for k, v in self.values.items()]
        return "\n".join(lines) + "\n"


def _toml(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    return repr(value)


def _pool(runs: list[Run]) -> pd.DataFrame:
    """The runs' logs as one, steps and episodes offset (a gap of one step between runs), with x."""
    frames, step0, ep0 = [], 0, 0
    for run in runs:
        df = run.steps.copy()
        horizon = int(run.config.get("steps", len(df)) or len(df))
        df["x"] = hf.progress(df, max(horizon, len(df)))
        df["step"] += step0
        df["episode"] += ep0
        step0, ep0 = int(df["step"].max()) + 2, int(df["episode"].max()) + 1
        frames.append(df)
    return pd.concat(frames, ignore_index=True)


def _rate(x: np.ndarray, y: np.ndarray, confidence: float, constant: Estimate | None = None
          ) -> tuple[Estimate, Estimate | None]:
    """(start, end or None): a ramp where its change is significant, else the constant rate."""
    change = hf.ramp_change(x, y, confidence)
    if np.isfinite(change.low) and (change.low > 0 or change.high < 0):
        return hf.ramp(x, y, confidence)
    if constant is None:
        k = float(np.sum(y))
        low, high = clopper_pearson(k, float(len(y)), confidence) if len(y) else (math.nan, math.nan)
        constant = Estimate(k / len(y) if len(y) else math.nan, low, high)
    return constant, None


def _prob(value: float) -> float:
    return round(min(max(float(value), 0.0), 1.0), 4) if math.isfinite(value) else 0.0


def _delay(df: pd.DataFrame, x: np.ndarray) -> tuple[int, int]:
    """The delay at x = 0 and x = 1: a weighted line through the modal gap of each bin of x (module docstring)."""
    gaps = hf.delays(df)
    if gaps.empty:
        return 0, 0
    gx = x[np.searchsorted(df["step"].to_numpy(), gaps["step"].to_numpy())]
    bins = np.minimum((gx * DELAY_BINS).astype(int), DELAY_BINS - 1)
    centre, mode, weight = [], [], []
    for b in np.unique(bins):
        g = gaps["delay"].to_numpy()[bins == b]
        centre.append(float(gx[bins == b].mean()))
        mode.append(float(pd.Series(g).mode().min()))
        weight.append(len(g))
    if len(centre) < 2:
        return (int(mode[0]),) * 2
    slope, intercept = np.polyfit(centre, mode, 1, w=np.sqrt(weight))
    return max(int(math.floor(intercept + 0.5)), 0), max(int(math.floor(intercept + slope + 0.5)), 0)


def _sigma(df: pd.DataFrame, confidence: float, seed: int = 0) -> Estimate:
    """σ̂ from the second differences of a_h inside episodes, off the bounds (module docstring), block bootstrap."""
    cols = sorted((c for c in df.columns if c.startswith("action_human_")), key=lambda c: int(c.rsplit("_", 1)[1]))
    a = df[cols].to_numpy(dtype=float)
    ep = df["episode"].to_numpy()
    inside = np.all(np.abs(a) < 1, axis=1)
    keep = (ep[2:] == ep[:-2]) & inside[2:] & inside[1:-1] & inside[:-2]
    second = (a[2:] - 2 * a[1:-1] + a[:-2])[keep]
    if len(second) < 10:
        return Estimate.nan()

    def sigma(d: np.ndarray) -> float:
        return float(1.4826 * np.median(np.abs(d - np.median(d))) / math.sqrt(6))

    blocks = np.array_split(second, min(hf.BLOCKS, len(second)))
    rng = np.random.default_rng(seed)
    boot = [sigma(np.concatenate([blocks[i] for i in rng.integers(0, len(blocks), len(blocks))]).ravel())
            for _ in range(300)]
    alpha = 1 - check_confidence(confidence)
    low, high = np.quantile(boot, [alpha / 2, 1 - alpha / 2])
    value = sigma(second.ravel())
    return Estimate(value, float(min(low, value)), float(max(high, value)))


def fit(runs: list[Run], *, confidence: float = 0.99, throttle_axis: int = 1) -> HumanFit:
    """The human best explaining the pooled logs of ``runs`` (module docstring)."""
    confidence = check_confidence(confidence)
    df = _pool(runs)
    x = df["x"].to_numpy()
    out = HumanFit({"kind": "simulated"})
    start, end = _delay(df, x)
    out.values["delay"] = start
    d_end = end if end != start else None
    if d_end is not None:
        out.values["delay_end"] = end
    viol = df["violation_novice"].to_numpy() == 1
    miss = viol & (df["intervene"].to_numpy() == 0)
    delayed = out.values["delay"] > 0 or d_end is not None
    if delayed:
        prev = df.groupby("episode")["intervene"].shift(fill_value=0).to_numpy() == 1
        rows = viol & prev
        out.notes.append("kappa from violating steps entered in control (a delay hides draws out of control); "
                         "lapse_length not fitted with a delay")
        constant = None
    else:
        rows, constant = viol, hf.miss_rate(df, confidence)
    k_start, k_end = _rate(x[rows], miss[rows].astype(float), confidence, constant)
    out.values["epsilon"], out.values["kappa"] = 0.0, _prob(k_start.value)
    out.intervals["kappa"] = k_start
    if k_end is not None:
        out.values["kappa_end"] = _prob(k_end.value)
        out.intervals["kappa_end"] = k_end
    on = df["intervene"].to_numpy() == 1
    e_start, e_end = _rate(x[on], df["violation_human"].to_numpy(dtype=float)[on], confidence)
    out.values["epsilon"] = _prob(e_start.value)
    out.intervals["epsilon"] = e_start
    if e_end is not None:
        out.values["epsilon_end"] = _prob(e_end.value)
        out.intervals["epsilon_end"] = e_end
    top = max(out.values["kappa"], out.values.get("kappa_end", 0.0))
    if not delayed and 0 < top < 1:
        lapse = hf.lapse_length(df, confidence)
        out.intervals["lapse_length"] = lapse
        if np.isfinite(lapse.low) and lapse.low > 1 / (1 - top) and math.isfinite(lapse.value):
            out.values["lapse_length"] = round(lapse.value, 3)
    if any(c.startswith("action_human_") for c in df.columns):
        _fit_actions(df, out, confidence, throttle_axis)
    return out


def _fit_actions(df: pd.DataFrame, out: HumanFit, confidence: float, throttle_axis: int) -> None:
    sigma = _sigma(df, confidence)
    if np.isfinite(sigma.low):
        out.intervals["action_sigma"] = sigma
        if sigma.low > NOISE_FLOOR:
            out.values["action_noise"], out.values["action_sigma"] = "gaussian", round(sigma.value, 4)
            out.notes.append("action_sigma from a_h's second differences: an upper estimate (the expert moves too)")
    if f"action_human_{throttle_axis}" in df.columns:
        braking, _ = hf.braking(df, throttle_axis)
        at_zero = int((df[f"action_human_{throttle_axis}"] == 0).sum())
        out.values["no_brake"] = braking == 0 and at_zero > 0


def fit_human_main(argv: list[str]) -> int:
    """``pvp-hitl fit-human RUN... [--out FILE]``: print (and write) the fitted ``[human]`` table."""
    p = argparse.ArgumentParser(prog="pvp-hitl fit-human", description=fit_human_main.__doc__)
    p.add_argument("runs", nargs="+", help="run directories of one human (their logs are pooled)")
    p.add_argument("--out", help="write the TOML here too (pvp-hitl train --config reads it)")
    p.add_argument("--confidence", type=float, default=0.99, help="level of the intervals and tests (0.99)")
    p.add_argument("--throttle-axis", type=int, default=1, help="the throttle component of a continuous action "
                   "(highway, MetaDrive: 1)")
    args = p.parse_args(argv)
    try:
        result = fit([load_run(r) for r in args.runs], confidence=args.confidence, throttle_axis=args.throttle_axis)
        text = result.to_toml(args.runs, check_confidence(args.confidence))
        if args.out:
            write_text(Path(args.out), text)
    except (ValueError, FileNotFoundError, OSError) as err:
        print(f"pvp-hitl fit-human: error: {err}", file=sys.stderr)
        return 2
    print(text, end="")
    return 0


__all__ = ["NOISE_FLOOR", "HumanFit", "fit", "fit_human_main"]
