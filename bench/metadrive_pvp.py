"""Benchmark: PVP with a perfect simulated human on MetaDrive for the paper's 40K steps, beside Table 1.

Trains with :func:`pvp_hitl.run.trainer.train` (PVP-TD3, appendix F's hyper-parameters, a perfect simulated
human: epsilon = kappa = delay = 0, release after 1 acceptable step) into ``bench/results/metadrive-pvp``
(resumed with :func:`pvp_hitl.run.trainer.resume` when that directory already holds an unfinished run), then
prints the test success rate (the novice alone on the 50 test scenes), the human data usage (human steps
and rate), the total safety cost during training, and the paper's PVP row (MetaDrive-Keyboard, a real
human): 0.857 success, 14.6K (0.37) human steps, 76.8 total cost. The simulated human follows the task's
default teacher (IDMPolicy with the look-ahead guard, :mod:`pvp_hitl.tasks.metadrive.planner`). Training
cost is shown both as cost steps and as crash events (onsets). Also reports the bound check
(:func:`analysis.bound.check`).

Runs offline (``PVP_HITL_METADRIVE_OFFLINE=1`` is set unless already set). Slow; run it under ``nice`` in the
background. Running it again on the same ``--out`` resumes a killed run from its last checkpoint.

    python bench/metadrive_pvp.py [--steps 40000] [--out bench/results/metadrive-pvp] [--seed 0] [--profile keyboard]
        [--release-after 1] [--eval-workers 0]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAPER = {"success_rate": 0.857, "human_steps": 14_600, "intervention_rate": 0.37, "total_safety_cost": 76.8}


def crash_events(out: Path) -> int:
    """Training crashes counted as events: steps with cost whose previous step (same episode) had none.

    MetaDrive charges cost 1 on every step in contact, so a car pinned against an obstacle for 100
    steps costs 100; the paper reports total safety cost as "the number of crashes during training".
    """
    import pandas as pd

    steps = pd.read_csv(out / "steps.csv", usecols=["episode", "cost"])
    hit = steps["cost"] > 0
    onset = hit & ~(hit.shift(1, fill_value=False) & (steps["episode"] == steps["episode"].shift(1)))
    return int(onset.sum())


def human_text(out: Path) -> str:
    """``", keyboard, release after 5"``: the run's device profile and release rule where not the defaults,
    as read from its ``config.toml``."""
    import tomllib

    from runlog.provenance import human_text as describe

    return describe(tomllib.loads((out / "config.toml").read_text()).get("human", {}))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=40_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default=str(ROOT / "bench" / "results" / "metadrive-pvp"))
    parser.add_argument("--eval-every", type=int, default=20_000, help="evaluate every N steps (0: only at the end)")
    parser.add_argument("--eval-episodes", type=int, default=50)
    parser.add_argument("--eval-workers", type=int, default=0,
                        help="evaluate in this many worker processes while training goes on (eval.workers)")
    parser.add_argument("--profile", default="", choices=("", "keyboard", "gamepad", "wheel"),
                        help="the simulated human's input device (the paper's MetaDrive row: keyboard)")
    parser.add_argument("--release-after", type=int, default=1,
                        help="acceptable novice proposals in a row before the human hands back control")
    args = parser.parse_args(argv)
    os.environ.setdefault("PVP_HITL_METADRIVE_OFFLINE", "1")
    sys.path.insert(0, str(ROOT))
    from pvp_hitl.config import RunConfig
    from pvp_hitl.run.trainer import resume, train

    out = Path(args.out)
    if (out / "summary.json").exists():
        summary = json.loads((out / "summary.json").read_text())
    elif (out / "config.toml").exists():
        print(f"resuming the run in {out}", flush=True)
        summary = resume(out)
    else:
        cfg = RunConfig.from_dict({
            "task": "metadrive", "algo": "pvp", "steps": args.steps, "seed": args.seed,
            "human": {"kind": "simulated", "epsilon": 0.0, "kappa": 0.0, "delay": 0,
                      "release_after": args.release_after, "profile": args.profile},
            "eval": {"every": args.eval_every, "episodes": args.eval_episodes, "workers": args.eval_workers},
            "run": {"progress": False, "checkpoint_every": 2000},
        })
        summary = train(cfg, out)
    if not (out / "provenance.json").exists():  # how the run was made, for paper_figures/bench_runs.py
        sys.path.insert(0, str(ROOT / "bench"))
        from _common import record_provenance, teacher_of

        label = f"pvp bench {summary['total_steps'] // 1000}K ({teacher_of(out)}{human_text(out)}, code {{commit}})"
        record_provenance(out, label=label, experiment="metadrive_pvp")
    final = summary["final_eval"] or {}
    rows = [
        ("test success rate", f"{final.get('success_rate', float('nan')):.3f}", f"{PAPER['success_rate']:.3f}"),
        ("human data usage", f"{summary['human_steps'] / 1000:.1f}K ({summary['intervention_rate']:.2f})",
         f"{PAPER['human_steps'] / 1000:.1f}K ({PAPER['intervention_rate']:.2f})"),
        ("total data usage", f"{summary['total_steps'] / 1000:.0f}K", "40K"),
        ("total safety cost", f"{summary['total_safety_cost']:.1f}", f"{PAPER['total_safety_cost']:.1f}"),
        ("  crash events", f"{summary.get('crash_events', crash_events(out))}", "(the paper's 'number of crashes')"),
        ("test episodic cost", f"{final.get('episodic_cost', float('nan')):.2f}", "0.898"),
        ("test episodic return", f"{final.get('episodic_return', float('nan')):.1f}", "353.6"),
        ("test route completion", f"{final.get('route_completion', float('nan')):.3f}", "-"),
    ]
    device = human_text(out)
    print(f"PVP on metadrive, perfect simulated human{device}, {summary['total_steps']} steps, seed {summary['seed']} "
          f"({summary['wall_time'] / 60:.0f} min, {summary['steps_per_second']:.1f} steps/s)")
    print(f"  {'':24s}{'this run':>16s}{'paper (Table 1)':>18s}")
    for name, ours, paper in rows:
        print(f"  {name:24s}{ours:>16s}{paper:>18s}")
    try:
        from analysis.bound import check

        rep = check(out)
        r = rep.discounted
        print(f"bound: tight check {rep.verdict} (margin {rep.tight.margin.value:.3f}), S = {r.S.value:.3f}  "
              f"(psi = {r.psi.value:.3f}, kappa_hat = {r.kappa_hat.value:.4f}, eps_hat = {r.epsilon_hat.value:.4f})")
    except Exception as err:  # noqa: BLE001 - the numbers above stand on their own
        print(f"bound check failed: {err!r}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
