"""CPU time of a MetaDrive step: MetaDrive's own code against the same-result fast path (issue 29).

    python bench/perf/metadrive_sim_speed.py                  # 1500 expert steps per contender and round, 3 rounds
    python bench/perf/metadrive_sim_speed.py --steps 600 --rounds 5

Contenders, each run in a fresh child process per round (MetaDrive allows one engine per process, and Bullet
carries state across resets, so a scene replayed in the same process is not bit-identical to its first play; a
fresh process replays it exactly):

* ``stock``: metadrive-simulator 0.4.3's own code, and the state snapshot as before issue 29;
* ``fast``: :mod:`pvp_hitl.tasks.metadrive.fast` (bit-identical,
  ``tests/pvp_hitl/tasks/metadrive/test_fast.py``).

Each step is a training step's work on the task: ``state()``, the teacher's action, the oracle on it,
``task.step``; the teacher drives, from the training scenes ``--seed``, ``--seed + 1``, ... (the same scenes for
both contenders). Measured in the child with ``time.process_time`` (CPU time; the engine's start is not timed),
contenders interleaved round by round (the order alternates); prints CPU microseconds per step, whole,
``task.step`` alone and ``state()`` alone, per round and the median, the paired ratio fast / stock, and the CPU
model; checks that both contenders saw the same steps (a digest of every observation, reward and info).
Writes ``bench/results/metadrive_sim_speed.json``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _common import cpu_model, machine, write_json  # noqa: E402

KEYS = ("us_per_step", "task_step_us", "state_us")


def drive(task, steps: int, seed: int) -> tuple[dict[str, float], str]:
    """``steps`` teacher steps from training scene ``seed`` on: CPU us per step (whole, task.step, state()) and
    a digest of the observations, rewards and infos."""
    clock, digest = time.process_time, hashlib.sha256()
    in_step = in_state = 0.0
    task.reset(seed=seed)
    start = clock()
    for _ in range(steps):
        t = clock()
        state = task.state()
        in_state += clock() - t
        action = task.expert(state)
        task.oracle(state, action)
        t = clock()
        obs, reward, terminated, truncated, info = task.step(action)
        in_step += clock() - t
        digest.update(obs.tobytes())
        digest.update(repr((reward, terminated, truncated, sorted(info.items()))).encode())
        if terminated or truncated:
            seed += 1
            task.reset(seed=seed)
    whole = clock() - start
    return {"us_per_step": 1e6 * whole / steps, "task_step_us": 1e6 * in_step / steps,
            "state_us": 1e6 * in_state / steps}, digest.hexdigest()


def worker(contender: str, steps: int, seed: int) -> None:
    """In a child process: one contender's drive, printed as JSON."""
    os.environ.setdefault("PVP_HITL_METADRIVE_OFFLINE", "1")
    from pvp_hitl.tasks import make_task

    task = make_task("metadrive", process="local", fast=contender == "fast")
    try:
        if task._sim.fast != (contender == "fast"):
            raise SystemExit("the fast path's self-check failed on this machine: it cannot be timed")
        row, digest = drive(task, steps, seed)
    finally:
        task.close()
    print(json.dumps({"row": row, "digest": digest}))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=1500)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--worker", choices=["stock", "fast"], help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        return worker(args.worker, args.steps, args.seed)
    info = {**machine(), "cpu_model": cpu_model()}
    names = ["stock", "fast"]
    rounds: dict[str, list[dict]] = {name: [] for name in names}
    digests: dict[str, set[str]] = {name: set() for name in names}
    for r in range(args.rounds):
        for name in names[r % 2:] + names[: r % 2]:  # the order alternates each round
            out = subprocess.run([sys.executable, __file__, "--worker", name, "--steps", str(args.steps), "--seed",
                                  str(args.seed)], capture_output=True, text=True, check=True).stdout
            result = json.loads(out.strip().splitlines()[-1])
            row = result["row"]
            rounds[name].append(row)
            digests[name].add(result["digest"])
            print(f"  round {r + 1}/{args.rounds} {name:6s} {row['us_per_step']:8.0f} us/step CPU "
                  f"(task.step {row['task_step_us']:6.0f}, state {row['state_us']:5.0f})", file=sys.stderr, flush=True)
    same = digests["stock"] == digests["fast"] and len(digests["fast"]) == 1
    summary = {name: {**{k: statistics.median(r[k] for r in rounds[name]) for k in KEYS}, "rounds": rounds[name]}
               for name in names}
    for key in KEYS:  # paired: the ratio within each round, median
        summary["fast"][f"{key}_vs_stock"] = statistics.median(
            a[key] / b[key] for a, b in zip(rounds["fast"], rounds["stock"], strict=True))
    print(f"\nmetadrive: {args.steps} teacher steps x {args.rounds} rounds, CPU {info['cpu_model']}, "
          f"load {info['loadavg_start'][0]:.1f}; identical observations, rewards and infos: {same}")
    print(f"{'contender':10s} {'us/step (all)':>14s} {'task.step':>10s} {'state()':>8s}")
    for name in names:
        row = summary[name]
        print(f"{name:10s} {row['us_per_step']:14.0f} {row['task_step_us']:10.0f} {row['state_us']:8.0f}")
    fast = summary["fast"]
    print(f"fast / stock: {fast['us_per_step_vs_stock']:.2f} of the CPU time per step (task.step alone "
          f"{fast['task_step_us_vs_stock']:.2f}, state() alone {fast['state_us_vs_stock']:.2f})")
    path = write_json("metadrive_sim_speed", {"steps": args.steps, "seed": args.seed, "identical": same,
                                              "contenders": summary}, info)
    print(f"wrote {path}")
    if not same:
        raise SystemExit("the contenders' trajectories differ: the fast path is not same-result here")


if __name__ == "__main__":
    main()
