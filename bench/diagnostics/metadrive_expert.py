"""Benchmark of the MetaDrive task: a teacher alone on the 50 test scenes, the oracle on its states, speed.

Teachers (``--teacher``, the task's keyword): ``idm-guard`` (the default: MetaDrive's IDMPolicy with the
look-ahead braking guard), ``idm`` (IDMPolicy alone), ``ppo`` (MetaDrive's shipped PPO expert).
Prints the teacher's success rate (``arrive_dest``; the paper's human demonstrator reached 0.97), its crash
events per episode (onsets of cost from a crash into a vehicle or an object), its crash rate (episodes with
one), out-of-road rate and mean episodic cost; how often the guard changed IDM's action; the
fraction of its steps with ``C(s, expert(s)) = 0`` (target >= 99 %); how often the oracle flags a uniformly
random action on the expert's states (and how often for each of its two criteria); env steps/s and the
microseconds of ``state()``, expert and oracle. Exits with status 1 if the C = 0 target (99.5 %) is missed.

Runs offline (``PVP_HITL_METADRIVE_OFFLINE=1`` is set unless already set).

    python bench/diagnostics/metadrive_expert.py [--episodes 50] [--teacher idm-guard|idm|ppo] [--json FILE]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=50, help="test episodes (at most 50)")
    parser.add_argument("--teacher", default="idm-guard", choices=["idm-guard", "idm", "ppo"])
    parser.add_argument("--json", help="also write the numbers to this file")
    args = parser.parse_args(argv)
    os.environ.setdefault("PVP_HITL_METADRIVE_OFFLINE", "1")
    sys.path.insert(0, str(ROOT))
    from pvp_hitl.tasks import make_task

    task = make_task("metadrive", teacher=args.teacher)
    rng = np.random.default_rng(0)
    seeds = task.test_seeds[: args.episodes]
    clock = time.perf_counter
    t_step = t_state = t_expert = t_oracle = 0.0
    steps = flagged = rand_flagged = rand_unlikely = rand_unsafe = 0
    successes = crashes = offroad = events = guarded = 0
    costs, completions = [], []
    wall = clock()
    for seed in seeds:
        task.reset(seed=seed)
        done, info, cost, crashed, start, prev = False, {}, 0.0, False, steps, False
        while not done:
            t0 = clock()
            state = task.state()
            t1 = clock()
            action = task.expert(state)
            t2 = clock()
            guarded += bool(getattr(task.expert, "plan", lambda s: (None, False))(state)[1])
            flagged += task.oracle(state, action)
            t3 = clock()
            rand = rng.uniform(-1.0, 1.0, 2).astype(np.float32)
            unlikely, unsafe = task.oracle.unlikely(state, rand), task.oracle.unsafe(state, rand)
            rand_flagged += unlikely or unsafe
            rand_unlikely += unlikely
            rand_unsafe += unsafe
            t4 = clock()
            _, _, terminated, truncated, info = task.step(action)
            t5 = clock()
            t_state, t_expert, t_oracle = t_state + t1 - t0, t_expert + t2 - t1, t_oracle + t3 - t2
            t_step += t5 - t4
            cost += info["cost"]
            hit = info["crash_vehicle"] or info["crash_object"]
            events += hit and not prev
            crashed, prev = crashed or hit, hit
            steps += 1
            done = terminated or truncated
        successes += info["success"]
        crashes += crashed
        offroad += info["out_of_road"]
        costs.append(cost)
        completions.append(info["route_completion"])
        print(f"  seed {seed}: success={info['success']!s:5} crash={crashed!s:5} out_of_road={info['out_of_road']!s:5} "
              f"cost={cost:6.0f} route={info['route_completion']:.2f} steps={steps - start}", flush=True)
    wall = clock() - wall
    n = len(seeds)
    ok_rate = 1.0 - flagged / steps
    print(f"metadrive teacher {args.teacher!r} over {n} test scenes ({steps} steps, {wall:.0f} s wall)")
    print(f"  success rate               {successes / n:.3f}   (paper's human demonstrator: 0.97)")
    print(f"  crash events per episode   {events / n:.3f}   ({events} onsets; "
          f"episodes with a crash: {crashes / n:.3f})")
    print(f"  out of road                {offroad / n:.3f}")
    print(f"  guard changed IDM's action {guarded / steps:.2%} of the steps")
    print(f"  episodic cost              mean {np.mean(costs):.1f}, median {np.median(costs):.0f}; "
          f"route completion {np.mean(completions):.3f}")
    print(f"  steps with C(s,expert)=0   {ok_rate:.2%}   ({flagged} flagged)")
    print(f"  random actions flagged     {rand_flagged / steps:.2%}   (unlikely: {rand_unlikely / steps:.2%}, "
          f"unsafe: {rand_unsafe / steps:.2%})")
    print(f"  task.step                  {steps / t_step:.0f} steps/s   ({1e6 * t_step / steps:.0f} us)")
    print(f"  loop with expert + oracle  {steps / (t_step + t_state + t_expert + t_oracle):.0f} steps/s")
    print(f"  state()                    {1e6 * t_state / steps:.0f} us")
    print(f"  expert(state)              {1e6 * t_expert / steps:.0f} us")
    print(f"  oracle(state, a)           {1e6 * t_oracle / steps:.0f} us")
    task.close()
    if args.json:
        import json

        Path(args.json).write_text(json.dumps({
            "teacher": args.teacher, "episodes": n, "steps": steps, "success_rate": successes / n,
            "crash_events_per_episode": events / n, "crash_episode_rate": crashes / n, "out_of_road": offroad / n,
            "episodic_cost_mean": float(np.mean(costs)), "route_completion": float(np.mean(completions)),
            "teacher_ok_rate": ok_rate, "random_flagged": rand_flagged / steps, "guarded_steps": guarded / steps,
            "step_us": 1e6 * t_step / steps, "state_us": 1e6 * t_state / steps, "expert_us": 1e6 * t_expert / steps,
            "oracle_us": 1e6 * t_oracle / steps, "wall_s": wall}, indent=2))
    print("target C=0 >= 99.5%:", "met" if ok_rate >= 0.995 else "MISSED")
    return 0 if ok_rate >= 0.995 else 1


if __name__ == "__main__":
    sys.exit(main())
