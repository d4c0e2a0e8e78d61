"""Where the time of one PVP training step goes, by part, on highway or MetaDrive (issue 29).

Runs one PVP training of ``--steps`` steps (perfect simulated human, the CLI's learner defaults unless
``--set`` says otherwise) and a final evaluation of ``--eval-episodes`` test scenes, timing each part with
the wall clock and this thread's CPU clock (``time.thread_time``; nested parts are charged to the
outermost): the simulator step (``task._step``), the human's decision (``human.act``: the state
snapshot, the teacher and the oracle inside it), the batch sampling, the update, the novice's action,
the step log, and the rest of the loop (shared control, buffers, counters). MetaDrive's evaluation
simulator runs in a child process, whose CPU time is read with ``psutil``. Prints a table (ms per
training step) and writes ``--json``.

    python bench/perf/step_profile.py --task highway [--steps 2000] [--eval-episodes 3] [--set learner.precision=fp32]
    python bench/perf/step_profile.py --task metadrive --json bench/results/step_profile-metadrive.json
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
from _common import Clock, cpu_model, run_timed  # noqa: E402


def _value(text: str) -> Any:
    import tomllib

    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="highway", choices=("highway", "metadrive"))
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--eval-episodes", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a config key, e.g. "
                        "learner.precision=fp32")
    parser.add_argument("--json")
    args = parser.parse_args(argv)
    os.environ.setdefault("PVP_HITL_METADRIVE_OFFLINE", "1")
    sys.path.insert(0, str(ROOT))

    from pvp_hitl.config import RunConfig, set_key
    from pvp_hitl.run.trainer import Trainer

    data = {"task": args.task, "algo": "pvp", "steps": args.steps, "seed": args.seed,
            "human": {"kind": "simulated", "epsilon": 0.0, "kappa": 0.0, "delay": 0, "release_after": 1},
            "eval": {"every": 0, "episodes": args.eval_episodes}, "run": {"progress": False,
                                                                         "checkpoint_every": 10**9}}
    for item in args.set:
        key, _, text = item.partition("=")
        set_key(data, key, _value(text))
    cfg = RunConfig.from_dict(data)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as out:
        trainer = Trainer(cfg, out)
        setup = time.perf_counter() - t0
        clock = Clock()
        clock.wrap(trainer.task, "_step", "simulator step")
        clock.wrap(trainer.task, "state", "state snapshot")
        clock.wrap(trainer.human, "act", "human (teacher, oracle)")
        clock.wrap(trainer.sampler, "sample", "batch sampling")
        clock.wrap(trainer.learner, "update", "update")
        clock.wrap(trainer.learner, "act", "novice act")
        clock.wrap(trainer.evaluator, "evaluate", "final evaluation (parent)")
        opened = trainer.open

        def open_and_wrap_log(resume: bool = False) -> None:
            opened(resume)
            clock.wrap(trainer.record.step_log, "write", "step log")

        trainer.open = open_and_wrap_log
        summary, total_wall, total_cpu, child_cpu = run_timed(trainer)
    steps = summary["total_steps"]
    ev = "final evaluation (parent)"
    train_wall, train_cpu = total_wall - clock.wall[ev], total_cpu - clock.cpu[ev]
    resolved = trainer.cfg.learner
    adam = getattr(resolved, "adam", "flat")  # commits before learner.adam ran the flat kernel
    print(f"CPU: {cpu_model()}")
    print(f"PVP on {args.task}: {steps} steps (precision {resolved.precision}, adam {adam}) + final "
          f"evaluation of {args.eval_episodes} test scenes (setup {setup:.1f} s; run {total_wall:.1f} s wall)")
    print(f"  {'part':36s}{'wall ms/step':>14s}{'cpu ms/step':>13s}{'calls':>8s}")
    rows = {p: (1e3 * clock.wall[p] / steps, 1e3 * clock.cpu[p] / steps, clock.calls[p])
            for p in sorted(clock.wall, key=lambda k: -clock.wall[k]) if p != ev}
    rows["rest of the loop"] = (1e3 * (train_wall - sum(clock.wall[p] for p in rows)) / steps,
                                1e3 * (train_cpu - sum(clock.cpu[p] for p in rows)) / steps, 0)
    rows["training loop, total"] = (1e3 * train_wall / steps, 1e3 * train_cpu / steps, steps)
    for part, (wms, cms, n) in rows.items():
        print(f"  {part:36s}{wms:14.2f}{cms:13.2f}{n:8d}")
    print(f"  final evaluation: {clock.wall[ev]:.1f} s wall, parent CPU {clock.cpu[ev]:.1f} s, "
          f"child (simulator) CPU {child_cpu:.1f} s; success {summary['final_eval']['success_rate']:.2f}")
    if args.json:
        from _common import machine

        Path(args.json).write_text(json.dumps({
            "task": args.task, "steps": steps, "eval_episodes": args.eval_episodes, "set": args.set,
            "precision": resolved.precision, "adam": adam, "setup_s": setup,
            "run_wall_s": total_wall,
            "per_step_ms": {p: {"wall": r[0], "cpu": r[1]} for p, r in rows.items()},
            "eval_wall_s": clock.wall[ev], "eval_parent_cpu_s": clock.cpu[ev], "eval_child_cpu_s": child_cpu,
            "cpu_model": cpu_model(), "machine": machine()}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
