"""Shared-control + simulated-human overhead over the raw environment step.

    python bench/perf/overhead.py                      # minigrid-tworoom and highway, 5 rounds
    python bench/perf/overhead.py --tasks highway --rounds 7 --steps 2000

For each task a novice drives ``NoviceEnv`` with a perfect ``SimulatedHuman`` (ε = κ = 0, delay 0)
inside: the novice proposes the expert's action perturbed (highway: Gaussian noise σ = 0.1 per axis;
MiniGrid: a random action with probability 0.3), so the human takes over now and then. The novice's
own computation is outside the timed region. The behaviour actions of those episodes are recorded and
replayed with raw ``task.step`` on the same layouts (same task seeds), so both loops step the
simulator through identical states. Only ``step`` calls are timed (resets are not). Overhead =
(NoviceEnv.step − task.step) / task.step, per round, median over rounds; rounds alternate the order.
What the overhead contains: the state snapshot, the human's decision (oracle on a_n, expert action),
the oracle on a_h, validating both actions and building the step record.
Writes ``bench/results/overhead.json``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402
from _common import machine, print_rows, setup_torch, write_json  # noqa: E402

from pvp_hitl.envs.novice_env import NoviceEnv, resolve_human  # noqa: E402
from pvp_hitl.tasks import make_task  # noqa: E402


def novice_policy(task, seed: int):
    rng = np.random.default_rng(seed)

    def act(state):
        a = task.expert(state)
        if task.discrete:
            return int(rng.integers(task.action_space.n)) if rng.random() < 0.3 else int(a)
        return np.clip(a + rng.normal(0.0, 0.1, a.shape), -1.0, 1.0).astype(np.float32)

    return act


def shared_run(task, steps: int, seed: int) -> tuple[float, float, list, dict]:
    """``steps`` NoviceEnv steps; returns (wall s, CPU s) inside step(), the episodes
    [(task_seed, behaviour actions)], and counts."""
    human = resolve_human({"epsilon": 0.0, "kappa": 0.0, "delay": 0}, task, seed=seed)
    env = NoviceEnv(task, human)
    novice = novice_policy(task, seed)
    _, info = env.reset(seed=seed)
    episodes, actions = [], []
    wall = cpu = 0.0
    interventions = 0
    for _ in range(steps):
        a = novice(env.state)
        w, c = time.perf_counter(), time.thread_time()
        _, _, terminated, truncated, rec = env.step(a)
        cpu += time.thread_time() - c
        wall += time.perf_counter() - w
        actions.append(rec["action_behavior"])
        interventions += rec["intervene"]
        if terminated or truncated:
            episodes.append((info["task_seed"], actions))
            actions = []
            _, info = env.reset()
    if actions:
        episodes.append((info["task_seed"], actions))
    return wall, cpu, episodes, {"interventions": interventions}


def raw_replay(task, episodes: list) -> tuple[float, float]:
    wall = cpu = 0.0
    for task_seed, actions in episodes:
        task.reset(seed=int(task_seed))
        for a in actions:
            w, c = time.perf_counter(), time.thread_time()
            task.step(a)
            cpu += time.thread_time() - c
            wall += time.perf_counter() - w
    return wall, cpu


def measure(task_id: str, steps: int, rounds: int) -> dict:
    task = make_task(task_id)
    _, _, episodes, counts = shared_run(task, steps, seed=0)  # warm-up; the trajectories to replay
    raw_replay(task, episodes)
    rows = []
    for r in range(rounds):
        order = ("shared", "raw") if r % 2 == 0 else ("raw", "shared")
        res = {}
        for kind in order:
            if kind == "shared":
                w, c, eps, counts = shared_run(task, steps, seed=0)
                assert [len(a) for _, a in eps] == [len(a) for _, a in episodes], "trajectories differ"
                res["shared"] = (w, c)
            else:
                res["raw"] = raw_replay(task, episodes)
        (ws, cs), (wr, cr) = res["shared"], res["raw"]
        rows.append({"shared_us": 1e6 * ws / steps, "raw_us": 1e6 * wr / steps, "shared_cpu_us": 1e6 * cs / steps,
                     "raw_cpu_us": 1e6 * cr / steps, "overhead_wall": ws / wr - 1, "overhead_cpu": cs / cr - 1})
        print(f"  {task_id} round {r + 1}/{rounds}: raw {rows[-1]['raw_us']:.0f} us, shared "
              f"{rows[-1]['shared_us']:.0f} us, overhead {100 * rows[-1]['overhead_wall']:.1f}% wall "
              f"{100 * rows[-1]['overhead_cpu']:.1f}% cpu", file=sys.stderr, flush=True)
    med = {k: statistics.median(r[k] for r in rows) for k in rows[0]}
    return {"median": med, "rounds": rows, "steps": steps, "episodes": len(episodes),
            "intervention_rate": counts["interventions"] / steps}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tasks", nargs="+", default=["minigrid-tworoom", "highway"])
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--steps", type=int, default=None, help="steps per round (default 5000 MiniGrid, 1500 highway)")
    args = p.parse_args()
    setup_torch()
    info = machine()
    results = {}
    for task_id in args.tasks:
        steps = args.steps or (1500 if task_id.startswith("highway") else 5000)
        results[task_id] = measure(task_id, steps, args.rounds)
    print_rows("Shared-control + simulated-human overhead over the raw task.step (medians over rounds)",
               [("task", 20), ("raw step", 10), ("NoviceEnv", 10), ("overhead", 9), ("(cpu)", 7), ("takeover", 9)],
               [(task_id, f"{m['raw_us']:.0f}us", f"{m['shared_us']:.0f}us", f"{100 * m['overhead_wall']:.1f}%",
                 f"{100 * m['overhead_cpu']:.1f}%", f"{r['intervention_rate']:.2f}")
                for task_id, r in results.items() for m in [r["median"]]])
    path = write_json("overhead", {"args": vars(args), "results": results}, info)
    print(f"\nwrote {path}")


if __name__ == "__main__":
    main()
