"""What ``run.monitor_bound`` costs (issue #35): the monitor's work at an episode end after n episodes, and a
whole training run with and without it.

    nice python bench/perf/bound_monitor_cost.py [--episodes 100 1000 3000] [--steps 3000] [--rounds 2]

1. An episode end: ``BoundMonitor.update`` (one episode of 20 steps) and the tight margin's bounds
   (``test("tight")``, a search over the whole history: linear in n), CPU time per call, medians of 5,
   after n synthetic episodes (random indicators; the cost does not depend on their values).
2. A PVP run on minigrid-empty (``steps``, κ 0.3, ε 0.1, no evaluation but the final one), monitor off and
   "log", interleaved over ``rounds``: CPU seconds (``time.process_time``) and the episodes it logged; with
   ``--learner small`` (1 gradient step of batch 32 per step: the monitor's share at its largest) or
   ``default`` (appendix F's DQN column).

Prints markdown and the CPU model; writes bench/results/bound_monitor_cost-<learner>.json.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[2]


def episode(rng: np.random.Generator, number: int, length: int = 20) -> pd.DataFrame:
    i = (rng.random(length) < 0.4).astype(int)
    cn, ch = (rng.random(length) < 0.5).astype(int), (rng.random(length) < 0.1).astype(int)
    return pd.DataFrame({"episode": number, "t": np.arange(length), "intervene": i, "violation_novice": cn,
                         "violation_human": ch, "violation_behavior": (1 - i) * cn + i * ch})


def episode_end_cost(counts: list[int]) -> list[dict]:
    from analysis.monitor import BoundMonitor

    rng = np.random.default_rng(0)
    monitor = BoundMonitor(gamma=0.99, kappa=0.3, epsilon=0.1, horizon=20)
    rows, done = [], 0
    for n in sorted(counts):
        monitor.update(pd.concat([episode(rng, k) for k in range(done, n)]))
        done = n
        update, bounds = [], []
        for _ in range(5):
            t = time.process_time()
            monitor.update(episode(rng, done))
            update.append(time.process_time() - t)
            done += 1
            t = time.process_time()
            monitor.test("tight")
            bounds.append(time.process_time() - t)
        rows.append({"episodes": n, "update_ms": 1e3 * float(np.median(update)),
                     "bounds_ms": 1e3 * float(np.median(bounds))})
    return rows


SMALL = {"gradient_steps": 1, "batch_size": 32, "learning_starts": 50}  # a cheap step: the monitor's share is large


def one_run(mode: str, steps: int, learner: str) -> dict:
    """One run in this process (a fresh one per contender: ``--one MODE``); ``learner`` "small" or "default"
    (appendix F's DQN column: 32 gradient steps of batch 256 per step)."""
    from pvp_hitl.config import RunConfig
    from pvp_hitl.run.trainer import train

    cfg = RunConfig.from_dict({"task": "minigrid-empty", "steps": steps, "seed": 0,
                               "human": {"kappa": 0.3, "epsilon": 0.1}, "eval": {"every": 0, "episodes": 2},
                               "learner": SMALL if learner == "small" else {},
                               "run": {"progress": False, "monitor_bound": mode}})
    with tempfile.TemporaryDirectory() as tmp:
        t = time.process_time()
        summary = train(cfg, Path(tmp) / "run")
        return {"cpu_s": time.process_time() - t, "episodes": summary["episodes"]}


def run_cost(steps: int, rounds: int, learner: str) -> list[dict]:
    out = []
    for r in range(rounds):
        for mode in ("off", "log"):
            res = subprocess.run([sys.executable, __file__, "--one", mode, "--steps", str(steps), "--learner", learner],
                                 check=True, capture_output=True, text=True, cwd=ROOT)
            out.append({"round": r, "mode": mode, **json.loads(res.stdout.strip().splitlines()[-1])})
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--episodes", type=int, nargs="+", default=[100, 1000, 3000])
    p.add_argument("--steps", type=int, default=3000)
    p.add_argument("--rounds", type=int, default=2)
    p.add_argument("--learner", choices=("small", "default"), default="small",
                   help="small: 1 gradient step of batch 32 per step; default: appendix F's DQN column")
    p.add_argument("--one", choices=("off", "log"), help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.one:
        print(json.dumps(one_run(args.one, args.steps, args.learner)))
        return 0
    cpu = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
    model = next((line.split(":", 1)[1].strip() for line in cpu.splitlines() if line.startswith("Model name")),
                 platform.processor())
    ends = episode_end_cost(args.episodes)
    runs = run_cost(args.steps, args.rounds, args.learner)
    print(f"CPU: {model}\n\n| episodes so far | update (ms) | tight margin's bounds (ms) |\n|---:|---:|---:|")
    for r in ends:
        print(f"| {r['episodes']} | {r['update_ms']:.2f} | {r['bounds_ms']:.2f} |")
    print(f"\n| round | monitor | CPU s ({args.steps} steps, {args.learner} learner) | episodes |")
    print("|---:|---|---:|---:|")
    for r in runs:
        print(f"| {r['round']} | {r['mode']} | {r['cpu_s']:.1f} | {r['episodes']} |")
    (ROOT / "bench" / "results" / f"bound_monitor_cost-{args.learner}.json").write_text(
        json.dumps({"cpu": model, "episode_end": ends, "runs": runs, "args": vars(args)}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
