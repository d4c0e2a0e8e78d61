"""Benchmark of a highway task: the expert over the 50 test episodes, the oracle on its states, speed.

    python bench/diagnostics/highway_expert.py                       # the default highway task (issue 16)
    python bench/diagnostics/highway_expert.py --task highway-easy   # the earlier task
    python bench/diagnostics/highway_expert.py --set vehicles_density=0.8   # a difficulty knob (a task option)

Prints, for the expert: success rate (target >= 95 %), crash-free rate, the fraction of its steps with
``C(s, expert(s)) = 0`` (target >= 99.5 %), lane changes per episode, arrival step over the time limit
(the destination is set for ~0.75), raw ``task.step`` steps/s (target >= 300) and microseconds per
``state()``, expert, oracle and ``violating_action`` call. On ``highway`` also the baselines that must
fail: a braking car (always full brake; target 0 successes) and the lane-keeping IDM expert of
``highway-easy`` (does not overtake). Exits with status 1 if a target is missed. Writes
``bench/results/highway_expert-<task>.json``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _common import machine, write_json  # noqa: E402

from pvp_hitl.tasks import make_task  # noqa: E402
from pvp_hitl.tasks.highway.expert import HighwayExpert  # noqa: E402


def drive(task, policy, seeds, timed: bool) -> dict:
    """Run ``policy(state)`` on ``seeds``; success, crashes, arrival steps, oracle flags and timings."""
    rng = np.random.default_rng(0)
    clock = time.perf_counter
    t = dict(step=0.0, state=0.0, expert=0.0, oracle=0.0, viol=0.0)
    steps = flagged = unsafe = lane_changes = 0
    successes, crash_free, arrivals, completions = 0, 0, [], []
    for seed in seeds:
        task.reset(seed=seed)
        done, info, cost, k, lane = False, {}, 0.0, 0, None
        while not done:
            t0 = clock()
            state = task.state()
            t1 = clock()
            action = policy(state)
            t2 = clock()
            if timed:
                violation = task.oracle(state, action)
                t3 = clock()
                task.oracle.violating_action(state, rng)
                t4 = clock()
                flagged += violation
                unsafe += violation and task.oracle.unsafe(state, action)
                t["state"] += t1 - t0
                t["expert"] += t2 - t1
                t["oracle"] += t3 - t2
                t["viol"] += t4 - t3
            t4 = clock()
            _, _, terminated, truncated, info = task.step(action)
            t["step"] += clock() - t4
            lane_changes += lane is not None and state.lane_index != lane
            lane = state.lane_index
            cost += info["cost"]
            steps += 1
            k += 1
            done = terminated or truncated
        crash_free += cost == 0.0
        successes += bool(info["success"])
        completions.append(float(info["route_completion"]))
        if info["success"]:
            arrivals.append(k)
    n = len(seeds)
    return {"episodes": n, "steps": steps, "success": successes / n, "crash_free": crash_free / n,
            "route_completion": float(np.mean(completions)), "arrival_steps": arrivals,
            "arrival_fraction_median": statistics.median(arrivals) / task.max_episode_steps if arrivals else None,
            "arrival_fraction_max": max(arrivals) / task.max_episode_steps if arrivals else None,
            "lane_changes_per_episode": lane_changes / n, "c_zero_rate": 1.0 - flagged / steps,
            "flagged": flagged, "flagged_by_lookahead": unsafe, "step_per_s": steps / t["step"],
            **{f"{k}_us": 1e6 * v / steps for k, v in t.items() if k != "step"}}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="highway", help="highway or highway-easy")
    parser.add_argument("--episodes", type=int, default=50, help="test episodes (at most 50)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="a task option (JSON value), e.g. --set vehicles_density=0.8; repeatable")
    args = parser.parse_args(argv)
    options = {}
    for item in args.set:
        key, sep, value = item.partition("=")
        if not sep:
            parser.error(f"--set wants KEY=VALUE, got {item!r}")
        try:
            options[key] = json.loads(value)
        except json.JSONDecodeError:
            parser.error(f"--set {key}: {value!r} is not a JSON value")
    info = machine()
    task = make_task(args.task, **options)
    seeds = task.test_seeds[: args.episodes]
    wall = time.perf_counter()
    res = {"expert": drive(task, task.expert, seeds, timed=True)}
    if args.task != "highway-easy":
        brake = np.array([0.0, -1.0], dtype=np.float32)
        res["brake"] = drive(task, lambda s: brake, seeds, timed=False)
        res["lane_keeping"] = drive(task, HighwayExpert(), seeds, timed=False)
    wall = time.perf_counter() - wall
    e = res["expert"]
    print(f"{args.task}: expert over {e['episodes']} test episodes ({e['steps']} steps, {wall:.1f} s wall)")
    print(f"  success                    {e['success']:.1%}   (crash-free {e['crash_free']:.1%}, "
          f"route completion {e['route_completion']:.3f})")
    if e["arrival_fraction_median"] is not None:
        print(f"  arrival / time limit       median {e['arrival_fraction_median']:.2f}, "
              f"max {e['arrival_fraction_max']:.2f}")
    print(f"  lane changes per episode   {e['lane_changes_per_episode']:.1f}")
    print(f"  steps with C(s,expert)=0   {e['c_zero_rate']:.2%}   ({e['flagged']} flagged, "
          f"{e['flagged_by_lookahead']} by the look-ahead)")
    print(f"  task.step                  {e['step_per_s']:.0f} steps/s   ({1e6 / e['step_per_s']:.0f} us)")
    for k in ("state", "expert", "oracle", "viol"):
        print(f"  {k:26s} {e[k + '_us']:.1f} us")
    for name in ("brake", "lane_keeping"):
        if name in res:
            r = res[name]
            print(f"  {name:26s} success {r['success']:.1%}, crash-free {r['crash_free']:.1%}, "
                  f"route completion {r['route_completion']:.3f}")
    task.close()
    targets = [("success >= 95%", e["success"] >= 0.95), ("C=0 >= 99.5%", e["c_zero_rate"] >= 0.995),
               ("steps/s >= 300", e["step_per_s"] >= 300)]
    if "brake" in res:
        targets.append(("braking car 0 successes", res["brake"]["success"] == 0.0))
    missed = [name for name, ok in targets if not ok]
    print("targets:", "all met" if not missed else "MISSED " + ", ".join(missed))
    suffix = "".join(f"-{k}={v}" for k, v in sorted(options.items()))
    write_json(f"highway_expert-{args.task}{suffix}", {"task": args.task, "options": options, "results": res,
                                                       "missed": missed}, info)
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
