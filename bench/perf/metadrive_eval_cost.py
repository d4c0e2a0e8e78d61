"""CPU time of a MetaDrive evaluation step, in the trainer's process and in the evaluation simulator's (issue 29).

    python bench/perf/metadrive_eval_cost.py [--episodes 6] [--stock] [--json FILE]

An evaluation (:func:`pvp_hitl.run.evaluation.evaluate`) as the trainer runs it: a second MetaDrive task, whose
simulator is a child process, plays the first ``--episodes`` validation and test scenes with a fixed policy read
from the observation (steer towards the side with more room, throttle 0.6: it drives until it leaves the road
or hits something, like an early novice). The scenes' maps are built first (one reset each, not timed). Prints
the evaluation's steps and CPU milliseconds per step in this process (``time.process_time``: the policy, the
pipe) and in the child (``psutil``: the simulator); ``--stock`` runs MetaDrive's own code in the child
(``fast=False``). Run it with another tree's ``PYTHONPATH`` (and this file copied there) for that tree's cost.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=6)
    parser.add_argument("--stock", action="store_true", help="MetaDrive's own code (fast=False)")
    parser.add_argument("--json")
    args = parser.parse_args(argv)
    os.environ.setdefault("PVP_HITL_METADRIVE_OFFLINE", "1")
    sys.path.insert(0, str(ROOT))
    sys.path.insert(0, str(ROOT / "bench"))
    import numpy as np
    import psutil
    from _common import cpu_model

    from pvp_hitl.run.evaluation import evaluate, split_seeds
    from pvp_hitl.tasks import make_task

    def policy(obs):
        return np.array([np.clip(4.0 * (obs[0] - obs[1]), -1.0, 1.0), 0.6], dtype=np.float32)

    options = {"fast": False} if args.stock else {}
    task = make_task("metadrive", process="subprocess", **options)
    steps = [0]
    step = task._step

    def counted(action):
        steps[0] += 1
        return step(action)

    task._step = counted
    child = psutil.Process(task._sim.proc.pid)
    try:
        for split in ("val", "test"):  # build the maps (MetaDrive keeps them)
            for seed in split_seeds(task, split)[: args.episodes]:
                task.reset(seed=int(seed))
        child0, own0, wall0 = sum(child.cpu_times()[:2]), time.process_time(), time.perf_counter()
        scores = {split: evaluate(task, policy, args.episodes, split) for split in ("val", "test")}
        child_cpu = sum(child.cpu_times()[:2]) - child0
        own_cpu, wall = time.process_time() - own0, time.perf_counter() - wall0
    finally:
        task.close()
    n = steps[0]
    row = {"steps": n, "episodes_per_split": args.episodes, "stock": args.stock, "wall_s": wall,
           "parent_ms_per_step": 1e3 * own_cpu / n, "child_ms_per_step": 1e3 * child_cpu / n,
           "scores": scores, "cpu_model": cpu_model(), "load_avg": os.getloadavg(), "tree": str(ROOT)}
    print(f"evaluation of {args.episodes} + {args.episodes} scenes: {n} steps, {wall:.1f} s wall; CPU per step "
          f"{row['parent_ms_per_step']:.2f} ms here + {row['child_ms_per_step']:.2f} ms in the simulator's process "
          f"(CPU {row['cpu_model']}, load {row['load_avg'][0]:.1f})")
    if args.json:
        Path(args.json).write_text(json.dumps(row, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
