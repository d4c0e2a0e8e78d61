"""Learning benchmark: PVP with a perfect simulated human against the RL baselines (issues 4, 16).

    python bench/learning.py minigrid        # PVP vs DQN on minigrid-tworoom, 10K steps, 3 seeds
    python bench/learning.py highway         # PVP vs TD3 on highway (issue 16), 30K steps, 3 seeds
    python bench/learning.py highway-td3-300k  # TD3 on highway, 300K steps, seed 0 (long; background)
    python bench/learning.py highway-easy    # the earlier highway (now highway-easy), 30K steps, 3 seeds

Runs go to ``bench/results/learning/<task>-<algo>[-<K>k]-s<seed>`` (the budget is in the name of the
suites added with issue 16, so that the 30K and 300K TD3 runs do not share a directory); a finished
run (with its ``summary.json``) is not run again and a killed one is resumed from its checkpoint, so a
killed benchmark resumes where it stopped. Prints the medians over seeds of the best and final test
success, the human data usage and the training crash events (cost events: on highway every crash or
off-road ends the episode, so the cost sum counts them), and writes ``bench/results/learning/<suite>.json``.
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
                 "eval_episodes": 50, "seeds": (0, 1, 2), "budget_in_name": False},
    "highway": {"task": "highway", "algos": ["pvp", "td3"], "steps": 30_000, "eval_every": 15_000,
                "eval_episodes": 50, "seeds": (0, 1, 2), "budget_in_name": True},
    "highway-td3-300k": {"task": "highway", "algos": ["td3"], "steps": 300_000, "eval_every": 50_000,
                         "eval_episodes": 50, "seeds": (0,), "budget_in_name": True},
    "highway-easy": {"task": "highway-easy", "algos": ["pvp", "td3"], "steps": 30_000, "eval_every": 5000,
                     "eval_episodes": 20, "seeds": (0, 1, 2), "budget_in_name": False},
}
OUT = ROOT / "bench" / "results" / "learning"


def run_dir(spec: dict, algo: str, seed: int) -> Path:
    """The run directory of one (suite, algo, seed)."""
    budget = f"-{spec['steps'] // 1000}k" if spec["budget_in_name"] else ""
    return OUT / f"{spec['task']}-{algo}{budget}-s{seed}"


def _run(args: tuple[str, str, int, int, int, int, str]) -> dict:
    from pvp_hitl.config import RunConfig
    from pvp_hitl.run.trainer import resume, train

    task, algo, seed, steps, every, episodes, out = args
    out = Path(out)
    if (out / "summary.json").exists():
        return json.loads((out / "summary.json").read_text())
    if (out / "config.toml").exists():
        return resume(out)
    cfg = RunConfig.from_dict({"task": task, "algo": algo, "steps": steps, "seed": seed,
                               "eval": {"every": every, "episodes": episodes}, "run": {"progress": False}})
    return train(cfg, out)


def main(suite: str, workers: int = 2) -> dict:
    """Run (or resume) every run of ``suite``, print the medians and write the suite JSON."""
    if suite not in SUITES:
        raise ValueError(f"unknown suite {suite!r}; known: {', '.join(SUITES)}")
    spec = SUITES[suite]
    seeds = spec["seeds"]
    jobs = [(spec["task"], algo, seed, spec["steps"], spec["eval_every"], spec["eval_episodes"],
             str(run_dir(spec, algo, seed))) for seed in seeds for algo in spec["algos"]]
    with ProcessPoolExecutor(workers) as pool:
        summaries = list(pool.map(_run, jobs))
    rows: dict[str, list[dict]] = {}
    for (_task, algo, seed, *_), s in zip(jobs, summaries, strict=True):
        rows.setdefault(algo, []).append({"seed": seed, "best_success": s["best_eval"]["success_rate"],
                                          "best_step": s["best_eval"]["step"],
                                          "final_success": s["final_eval"]["success_rate"],
                                          "final_route_completion": s["final_eval"]["route_completion"],
                                          "human_rate": s["intervention_rate"], "crash_events": s["total_safety_cost"],
                                          "train_success": s["train_success_rate"],
                                          "steps_per_second": s["steps_per_second"]})
    report: dict = {}
    print(f"{spec['task']}, {spec['steps']} steps, seeds {seeds} (medians)")
    print(f"{'algo':8s} {'best success':>12s} {'final success':>13s} {'human rate':>10s} {'crash events':>12s}")
    for algo, runs in rows.items():
        med = {k: statistics.median(r[k] for r in runs) for k in runs[0] if k != "seed"}
        report[algo] = {"median": med, "runs": runs}
        print(f"{algo:8s} {med['best_success']:12.3f} {med['final_success']:13.3f} {med['human_rate']:10.3f} "
              f"{med['crash_events']:12.1f}")
    if "pvp" in report and "td3" in report and report["td3"]["median"]["crash_events"] > 0:
        ratio = report["pvp"]["median"]["crash_events"] / report["td3"]["median"]["crash_events"]
        report["pvp_over_td3_crash_events"] = ratio
        print(f"PVP / TD3 training crash events (medians): {ratio:.3f}")
    report["spec"] = {**spec, "seeds": list(seeds)}
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / f"{suite}.json").write_text(json.dumps(report, indent=2))
    return report


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "minigrid", int(sys.argv[2]) if len(sys.argv) > 2 else 2)
