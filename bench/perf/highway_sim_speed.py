"""CPU time of a highway env step: highway-env's own simulation against the same-result fast one (issue 29).

    python bench/perf/highway_sim_speed.py                        # highway, 2000 expert steps, 3 rounds
    python bench/perf/highway_sim_speed.py --task highway-easy --steps 1000

Contenders (same seeds, same trajectories: the fast one is bit-identical,
tests/pvp_hitl/tasks/highway/test_fast_road.py):

* ``highway-env``: the task on highway-env's own ``Road`` (``fast_road = False``), with highway-env's Kinematics
  array and reward computed as before even where the task does not read them;
* ``c5f2a0f`` (``highway`` only): the simulation as it was before issue 29, the inlined neighbour search of
  ``StraightRoad`` and highway-env's act/step code (highway-easy then ran ``highway-env``);
* ``fast``: the default, :class:`~pvp_hitl.tasks.highway.fast_road.FastRoad`.

Each step is a training step's work on the task: ``state()``, the expert's action, the oracle on it,
``task.step``; the expert drives. Measured with ``time.process_time`` (CPU time, the work done whatever
else runs on a shared machine), contenders interleaved round by round; prints CPU microseconds per step,
whole and ``task.step`` alone, per round and the median, the ratios to each baseline, and the CPU model.
Writes ``bench/results/highway_sim_speed-<task>.json``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _common import cpu_model, machine, write_json  # noqa: E402

from pvp_hitl.tasks import make_task  # noqa: E402
from pvp_hitl.tasks.highway.road import StraightRoad  # noqa: E402
from pvp_hitl.tasks.highway.sim import RoadNetwork  # noqa: E402


def _previous_road(env) -> None:
    """The road of c5f2a0f's highway: StraightRoad's neighbour search, highway-env's act and step."""
    env.road = StraightRoad(
        network=RoadNetwork.straight_road_network(env.config["lanes_count"], speed_limit=30),
        np_random=env.np_random, record_history=env.config["show_trajectories"],
        neighbour_vehicles_connected_lanes=env.config["neighbour_vehicles_connected_lanes"])


def build(task_id: str, contender: str):
    task = make_task(task_id)
    if contender != "fast":
        task.env.task_reward = task.env.task_observation = False  # highway-env's reward and array, as before
        task.env.config["fast_road"] = False
    if contender == "c5f2a0f":
        task.env._create_road = lambda: _previous_road(task.env)
    return task


def drive(task, steps: int) -> tuple[float, float]:
    """CPU seconds of ``steps`` expert steps from seed 0 (then 1, 2, ...): (all of it, task.step alone)."""
    clock, seed, in_step = time.process_time, 0, 0.0
    task.reset(seed=seed)
    start = clock()
    for _ in range(steps):
        state = task.state()
        action = task.expert(state)
        task.oracle(state, action)
        t = clock()
        _, _, terminated, truncated, _ = task.step(action)
        in_step += clock() - t
        if terminated or truncated:
            seed += 1
            task.reset(seed=seed)
    return clock() - start, in_step


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--task", default="highway", choices=["highway", "highway-easy"])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    info = {**machine(), "cpu_model": cpu_model()}
    names = ["highway-env", "c5f2a0f", "fast"] if args.task == "highway" else ["highway-env", "fast"]
    tasks = {name: build(args.task, name) for name in names}
    rounds: dict[str, list[dict]] = {name: [] for name in names}
    for r in range(args.rounds):
        for name in names[r % len(names):] + names[: r % len(names)]:  # the order rotates each round
            whole, step = drive(tasks[name], args.steps)
            rounds[name].append({"us_per_step": 1e6 * whole / args.steps, "task_step_us": 1e6 * step / args.steps})
            print(f"  round {r + 1}/{args.rounds} {name:12s} {rounds[name][-1]['us_per_step']:8.0f} us/step CPU "
                  f"(task.step {rounds[name][-1]['task_step_us']:6.0f})", file=sys.stderr, flush=True)
    summary = {}
    for name in names:
        row = {key: statistics.median(r[key] for r in rounds[name]) for key in ("us_per_step", "task_step_us")}
        for base in names[:-1]:
            if name == "fast":
                for key in ("us_per_step", "task_step_us"):  # paired: the ratio within each round, median
                    row[f"{key}_vs_{base}"] = statistics.median(
                        a[key] / b[key] for a, b in zip(rounds[name], rounds[base], strict=True))
        summary[name] = {**row, "rounds": rounds[name]}
    print(f"\n{args.task}: {args.steps} expert steps x {args.rounds} rounds, CPU {info['cpu_model']}, "
          f"load {info['loadavg_start'][0]:.1f}")
    print(f"{'contender':12s} {'us/step (all)':>14s} {'task.step':>10s}")
    for name, row in summary.items():
        print(f"{name:12s} {row['us_per_step']:14.0f} {row['task_step_us']:10.0f}")
    for base in names[:-1]:
        fast = summary["fast"]
        print(f"fast / {base}: {fast[f'us_per_step_vs_{base}']:.2f} of the CPU time per step "
              f"(task.step alone {fast[f'task_step_us_vs_{base}']:.2f})")
    path = write_json(f"highway_sim_speed-{args.task}", {"steps": args.steps, "contenders": summary}, info)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
