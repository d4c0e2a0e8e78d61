"""Where the time of a PVP MetaDrive run goes: simulator, state snapshot, teacher + oracle, learner, evaluation.

Runs one PVP-TD3 training of ``--steps`` steps (perfect simulated human) with one final evaluation of
``--eval-episodes`` test scenes, and times each part of it with both the wall clock and this thread's CPU
clock (``time.thread_time``; on a loaded machine the wall time of a part grows with the load, its CPU time
much less). The evaluation's simulator runs in a child process: its CPU time is read with ``psutil``.
Prints a table (ms per training step, or seconds) and writes ``--json``.

    python bench/perf/metadrive_profile.py [--steps 2000] [--eval-episodes 3] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "bench"))
from _common import Clock, run_timed  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--eval-episodes", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json")
    args = parser.parse_args(argv)
    os.environ.setdefault("PVP_HITL_METADRIVE_OFFLINE", "1")
    sys.path.insert(0, str(ROOT))

    sys.path.insert(0, str(ROOT / "bench"))
    from _common import cpu_model

    from pvp_hitl.config import RunConfig
    from pvp_hitl.run.trainer import Trainer

    cfg = RunConfig.from_dict({
        "task": "metadrive", "algo": "pvp", "steps": args.steps, "seed": args.seed,
        "human": {"kind": "simulated", "epsilon": 0.0, "kappa": 0.0, "delay": 0, "release_after": 1},
        "eval": {"every": 0, "episodes": args.eval_episodes}, "run": {"progress": False, "checkpoint_every": 10**9},
    })
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as out:
        trainer = Trainer(cfg, out)
        setup = time.perf_counter() - t0
        clock = Clock()
        task = trainer.task
        clock.wrap(task._sim, "step", "simulator step")
        clock.wrap(task._sim, "state", "state snapshot (incl. IDM)")
        clock.wrap(type(task.expert), "__call__", "teacher + oracle")  # special methods: on the class
        clock.wrap(type(task.oracle), "__call__", "teacher + oracle")
        clock.wrap(trainer.learner, "update", "TD3 update")
        clock.wrap(trainer.learner, "act", "novice act")
        clock.wrap(trainer.evaluator, "evaluate", "final evaluation (parent)")
        eval_steps = [0]
        eval_step = trainer.eval_task._step

        def counted_step(action: Any) -> Any:
            eval_steps[0] += 1
            return eval_step(action)

        trainer.eval_task._step = counted_step
        summary, total_wall, total_cpu, child_cpu = run_timed(trainer)
    steps = summary["total_steps"]
    parts = sorted(clock.wall, key=lambda k: -clock.wall[k])
    ev = "final evaluation (parent)"
    train_wall = total_wall - clock.wall[ev]
    train_cpu = total_cpu - clock.cpu[ev]
    print(f"PVP on metadrive: {steps} steps + final evaluation of {args.eval_episodes} test scenes "
          f"(setup {setup:.1f} s; run {total_wall:.1f} s wall)")
    print(f"  {'part':30s}{'wall ms/step':>14s}{'cpu ms/step':>13s}{'calls':>8s}")
    rows = {}
    for part in parts:
        if part == ev:
            continue
        rows[part] = (1e3 * clock.wall[part] / steps, 1e3 * clock.cpu[part] / steps, clock.calls[part])
    rest = (1e3 * (train_wall - sum(clock.wall[p] for p in rows)) / steps,
            1e3 * (train_cpu - sum(clock.cpu[p] for p in rows)) / steps, 0)
    rows["rest of the loop"] = rest
    rows["training loop, total"] = (1e3 * train_wall / steps, 1e3 * train_cpu / steps, steps)
    for part, (wms, cms, n) in rows.items():
        print(f"  {part:30s}{wms:14.2f}{cms:13.2f}{n:8d}")
    n_eval = max(eval_steps[0], 1)
    print(f"  final evaluation: {clock.wall[ev]:.1f} s wall, parent CPU {clock.cpu[ev]:.1f} s, "
          f"child (simulator) CPU {child_cpu:.1f} s; {eval_steps[0]} steps: {1e3 * clock.cpu[ev] / n_eval:.2f} ms "
          f"parent + {1e3 * child_cpu / n_eval:.2f} ms child CPU per step; success "
          f"{summary['final_eval']['success_rate']:.2f}")
    if args.json:
        Path(args.json).write_text(json.dumps({
            "steps": steps, "eval_episodes": args.eval_episodes, "setup_s": setup, "run_wall_s": total_wall,
            "per_step_ms": {p: {"wall": r[0], "cpu": r[1]} for p, r in rows.items()},
            "eval_wall_s": clock.wall[ev], "eval_parent_cpu_s": clock.cpu[ev], "eval_child_cpu_s": child_cpu,
            "eval_steps": eval_steps[0], "cpu_model": cpu_model(),
            "load_avg": os.getloadavg()}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
