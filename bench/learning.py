"""Learning benchmark of issue 4: PVP with a perfect simulated human against the RL baselines.

    python bench/learning.py minigrid   # PVP vs DQN on minigrid-tworoom, 10K steps, 3 seeds
    python bench/learning.py highway    # PVP vs TD3 on highway, 30K steps, 3 seeds

Runs go to ``bench/results/learning/<task>-<algo>-s<seed>``; a finished run (with its
``summary.json``) is not run again, so a killed benchmark resumes where it stopped. Prints the
medians over seeds of the best and final test success within the budget, and of the human data
usage, and writes ``bench/results/learning/<suite>.json``.
"""

from __future__ import annotations

import json
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

SUITES = {
    "minigrid": {"task": "minigrid-tworoom", "algos": ["pvp", "dqn"], "steps": 10_000, "eval_every": 1000,
                 "eval_episodes": 50},
    "highway": {"task": "highway", "algos": ["pvp", "td3"], "steps": 30_000, "eval_every": 5000,
                "eval_episodes": 20},
}
SEEDS = (0, 1, 2)
OUT = ROOT / "bench" / "results" / "learning"


def _run(args: tuple[str, str, int, int, int, int]) -> dict:
    from pvp_hitl.config import RunConfig
    from pvp_hitl.run.trainer import resume, train

    task, algo, seed, steps, every, episodes = args
    out = OUT / f"{task}-{algo}-s{seed}"
    if (out / "summary.json").exists():
        return json.loads((out / "summary.json").read_text())
    if (out / "config.toml").exists():
        return resume(out)
    cfg = RunConfig.from_dict({"task": task, "algo": algo, "steps": steps, "seed": seed,
                               "eval": {"every": every, "episodes": episodes}, "run": {"progress": False}})
    return train(cfg, out)


def main(suite: str, workers: int = 2) -> None:
    spec = SUITES[suite]
    jobs = [(spec["task"], algo, seed, spec["steps"], spec["eval_every"], spec["eval_episodes"])
            for algo in spec["algos"] for seed in SEEDS]
    with ProcessPoolExecutor(workers) as pool:
        summaries = list(pool.map(_run, jobs))
    rows = {}
    for (_task, algo, seed, *_), s in zip(jobs, summaries, strict=True):
        rows.setdefault(algo, []).append({"seed": seed, "best_success": s["best_eval"]["success_rate"],
                                          "final_success": s["final_eval"]["success_rate"],
                                          "human_rate": s["intervention_rate"], "cost": s["total_safety_cost"],
                                          "steps_per_second": s["steps_per_second"]})
    report = {}
    print(f"{spec['task']}, {spec['steps']} steps, seeds {SEEDS} (medians)")
    print(f"{'algo':8s} {'best success':>12s} {'final success':>13s} {'human rate':>10s} {'train cost':>10s}")
    for algo, runs in rows.items():
        med = {k: statistics.median(r[k] for r in runs) for k in runs[0] if k != "seed"}
        report[algo] = {"median": med, "runs": runs}
        print(f"{algo:8s} {med['best_success']:12.3f} {med['final_success']:13.3f} {med['human_rate']:10.3f} "
              f"{med['cost']:10.1f}")
    report["spec"] = {**spec, "seeds": list(SEEDS)}
    (OUT / f"{suite}.json").write_text(json.dumps(report, indent=2))


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "minigrid", int(sys.argv[2]) if len(sys.argv) > 2 else 2)
