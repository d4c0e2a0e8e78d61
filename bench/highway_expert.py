"""Benchmark of the highway task: the expert over the 50 test episodes, the oracle on its states, speed.

Prints the crash-free rate of the expert (target >= 95 %), the fraction of its steps with
``C(s, expert(s)) = 0`` (target >= 99 %), raw ``task.step`` steps/s (target >= 150) and microseconds
per ``state()``, expert, oracle and ``violating_action`` call. Exits with status 1 if a target is missed.

Run from the repository root:  ``python bench/highway_expert.py [--episodes 50]``
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=50, help="test episodes (at most 50)")
    args = parser.parse_args(argv)
    try:
        from pvp_hitl.tasks import make_task
    except ModuleNotFoundError:  # run as a script from a checkout: put the repository root on the path
        sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
        from pvp_hitl.tasks import make_task

    task = make_task("highway")
    rng = np.random.default_rng(0)
    seeds = task.test_seeds[: args.episodes]
    clock = time.perf_counter
    t_step = t_state = t_expert = t_oracle = t_viol = 0.0
    steps = flagged = unsafe = crash_free = successes = 0
    speed_sum = 0.0
    wall = clock()
    for seed in seeds:
        task.reset(seed=seed)
        done, info = False, {}
        cost = 0.0
        while not done:
            t0 = clock()
            state = task.state()
            t1 = clock()
            action = task.expert(state)
            t2 = clock()
            violation = task.oracle(state, action)
            t3 = clock()
            task.oracle.violating_action(state, rng)
            t4 = clock()
            _, _, terminated, truncated, info = task.step(action)
            t5 = clock()
            t_state += t1 - t0
            t_expert += t2 - t1
            t_oracle += t3 - t2
            t_viol += t4 - t3
            t_step += t5 - t4
            flagged += violation
            unsafe += violation and task.oracle.unsafe(state, action)
            cost += info["cost"]
            speed_sum += info["speed"]
            steps += 1
            done = terminated or truncated
        crash_free += not info["crashed"] and cost == 0.0
        successes += bool(info["success"])
    wall = clock() - wall
    n = len(seeds)
    free_rate = crash_free / n
    ok_rate = 1.0 - flagged / steps
    steps_per_s = steps / t_step
    print(f"highway expert over {n} test episodes ({steps} steps, {wall:.1f} s wall)")
    print(f"  crash-free episodes        {crash_free}/{n} = {free_rate:.1%}   (success: {successes}/{n})")
    print(f"  steps with C(s,expert)=0   {ok_rate:.2%}   ({flagged} flagged, {unsafe} by the look-ahead)")
    print(f"  mean speed                 {speed_sum / steps:.1f} m/s")
    print(f"  task.step                  {steps_per_s:.0f} steps/s   ({1e6 * t_step / steps:.0f} us)")
    print(f"  loop with expert + oracle  {steps / (t_step + t_state + t_expert + t_oracle):.0f} steps/s")
    print(f"  state()                    {1e6 * t_state / steps:.1f} us")
    print(f"  expert(state)              {1e6 * t_expert / steps:.1f} us")
    print(f"  oracle(state, a)           {1e6 * t_oracle / steps:.1f} us")
    print(f"  oracle.violating_action    {1e6 * t_viol / steps:.1f} us")
    task.close()
    missed = [name for name, ok in [("crash-free >= 95%", free_rate >= 0.95), ("C=0 >= 99%", ok_rate >= 0.99),
                                    ("steps/s >= 150", steps_per_s >= 150)] if not ok]
    print("targets:", "all met" if not missed else "MISSED " + ", ".join(missed))
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
