"""Measured rates of the simulated human against its parameters (issue 3's "Must show").

    python bench/diagnostics/human_model_rates.py [--steps 8000] [--task minigrid-tworoom] [--highway-steps 1500]

A random novice on a MiniGrid task; prints, with exact 99% binomial intervals:
the error rate in control E[C(s,a_h) | I=1] for ε ∈ {0, 0.1, 0.3}; the miss rate
P(I=0 | C(s,a_n)=1) with delay 0 for κ ∈ {0, 0.2, 0.5}; the miss rate with κ=0 for delay 0, 1, 3.
Then highway × each device profile (none, keyboard, gamepad, wheel) at ε = κ = 0, delay 0: the
in-control error rate, i.e. each profile's effective ε (the oracle labels the profiled action, so
the bound's ε̂ = ε_eff counts the profile's noise; a check with ε = 0 is then violated). About a
minute for the highway part at 1500 steps per profile. The binomial intervals treat steps as
independent (takeovers come in runs, so they are somewhat narrow).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from scipy.stats import binomtest

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
from pvp_hitl.envs.rollout import rollout_log  # noqa: E402


def _rate(successes: int, trials: int) -> dict:
    ci = binomtest(successes, trials).proportion_ci(confidence_level=0.99)
    return {"rate": successes / trials, "n": trials, "low": ci.low, "high": ci.high}


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--steps", type=int, default=8000)
    p.add_argument("--task", default="minigrid-tworoom")
    p.add_argument("--highway-steps", type=int, default=1500, help="steps per profile on highway (0: skip)")
    args = p.parse_args()
    rows = []
    for eps in (0.0, 0.1, 0.3):
        log = rollout_log(args.task, human={"epsilon": eps}, steps=args.steps, seed=1)
        h = log[log.intervene == 1]
        rows.append({"param": f"epsilon={eps}", "target": eps, **_rate(int(h.violation_human.sum()), len(h))})
    for kappa in (0.0, 0.2, 0.5):
        log = rollout_log(args.task, human={"kappa": kappa}, steps=args.steps, seed=2)
        v = log[log.violation_novice == 1]
        rows.append({"param": f"kappa={kappa}", "target": kappa, **_rate(int((v.intervene == 0).sum()), len(v))})
    for delay in (0, 1, 3):
        log = rollout_log(args.task, human={"delay": delay}, steps=args.steps, seed=3)
        v = log[log.violation_novice == 1]
        rows.append({"param": f"delay={delay} (kappa=0)", "target": None,
                     **_rate(int((v.intervene == 0).sum()), len(v))})
    for profile in (None, "keyboard", "gamepad", "wheel") if args.highway_steps > 0 else ():
        human = {"epsilon": 0.0, "kappa": 0.0, "delay": 0, **({"profile": profile} if profile else {})}
        log = rollout_log("highway", human=human, steps=args.highway_steps, seed=4)
        h = log[log.intervene == 1]
        rows.append({"param": f"highway {profile or 'no profile'}", "target": 0.0 if profile is None else None,
                     **_rate(int(h.violation_human.sum()), len(h))})
    print(f"{'parameter':22s} {'target':>7s} {'measured':>9s} {'99% interval':>20s} {'n':>6s} inside")
    for r in rows:
        inside = "" if r["target"] is None else ("yes" if r["low"] <= r["target"] <= r["high"] else "NO")
        target = "" if r["target"] is None else f"{r['target']:.2f}"
        print(f"{r['param']:22s} {target:>7s} {r['rate']:9.4f} [{r['low']:.4f}, {r['high']:.4f}] {r['n']:6d} {inside}")
    out = Path(__file__).resolve().parents[1] / "results" / "human_model_rates.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
