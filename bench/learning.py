"""Learning benchmark of issues 4 and 15: PVP with a perfect simulated human against the RL baselines.

    python bench/learning.py minigrid   # PVP vs DQN (both ε schedules) on minigrid-tworoom, 10K steps, 3 seeds
    python bench/learning.py highway    # PVP vs TD3 on highway, 30K steps, 3 seeds

Runs go to ``bench/results/learning/<task>-<row>-s<seed>``; a finished run (with its
``summary.json``) is not run again and an unfinished one resumes from its checkpoint, so a killed
benchmark continues where it stopped. Prints, as medians over seeds, the final test success and the
test success of the checkpoint selected on the validation seeds (``best_eval``: never a maximum over
test), and the human data usage; writes ``bench/results/learning/<suite>.json``.

The DQN baseline runs under both ε-greedy schedules of issue 15 (fix 7): ``dqn-appendix``, appendix
F's table read literally (ε 0 → 0.05 over 30 %), and ``dqn-standard`` (1.0 → 0.05 over 10 %).
"""

from __future__ import annotations

import json
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

# row name -> (algo, learner overrides)
ROWS = {
    "pvp": ("pvp", {}),
    "dqn-appendix": ("dqn", {"exploration_schedule": "appendix"}),
    "dqn-standard": ("dqn", {"exploration_schedule": "standard"}),
    "td3": ("td3", {}),
}
SUITES = {
    "minigrid": {"task": "minigrid-tworoom", "rows": ["pvp", "dqn-appendix", "dqn-standard"], "steps": 10_000,
                 "eval_every": 1000, "eval_episodes": 50},
    "highway": {"task": "highway", "rows": ["pvp", "td3"], "steps": 30_000, "eval_every": 5000,
                "eval_episodes": 20},
}
SEEDS = (0, 1, 2)
OUT = ROOT / "bench" / "results" / "learning"


def _run(args: tuple[str, str, int, int, int, int]) -> dict:
    from pvp_hitl.config import RunConfig
    from pvp_hitl.run.trainer import resume, train

    task, row, seed, steps, every, episodes = args
    algo, learner = ROWS[row]
    out = OUT / f"{task}-{row}-s{seed}"
    if (out / "summary.json").exists():
        return json.loads((out / "summary.json").read_text())
    if (out / "config.toml").exists():
        return resume(out)
    cfg = RunConfig.from_dict({"task": task, "algo": algo, "steps": steps, "seed": seed, "learner": learner,
                               "eval": {"every": every, "episodes": episodes}, "run": {"progress": False}})
    return train(cfg, out)


def main(suite: str, workers: int = 2) -> None:
    spec = SUITES[suite]
    jobs = [(spec["task"], row, seed, spec["steps"], spec["eval_every"], spec["eval_episodes"])
            for seed in SEEDS for row in spec["rows"]]
    with ProcessPoolExecutor(workers) as pool:
        summaries = list(pool.map(_run, jobs))
    rows: dict[str, list[dict]] = {}
    for (_task, row, seed, *_), s in zip(jobs, summaries, strict=True):
        rows.setdefault(row, []).append({
            "seed": seed, "final_test_success": s["final_eval"]["success_rate"],
            "val_selected_test_success": s["best_eval"]["success_rate"], "val_selected_step": s["best_eval"]["step"],
            "human_rate": s["intervention_rate"], "cost": s["total_safety_cost"],
            "steps_per_second": s["steps_per_second"]})
    report = {}
    print(f"{spec['task']}, {spec['steps']} steps, seeds {SEEDS} (medians; test = {spec['eval_episodes']} test "
          f"episodes; 'val-selected' = the test success of the evaluation best on the validation seeds)")
    print(f"{'row':14s} {'final test':>10s} {'val-selected test':>17s} {'human rate':>10s} {'train cost':>10s}")
    for row, runs in rows.items():
        med = {k: statistics.median(r[k] for r in runs) for k in runs[0] if k != "seed"}
        report[row] = {"median": med, "runs": runs}
        print(f"{row:14s} {med['final_test_success']:10.3f} {med['val_selected_test_success']:17.3f} "
              f"{med['human_rate']:10.3f} {med['cost']:10.1f}")
    report["spec"] = {**spec, "seeds": list(SEEDS), "rows": {r: ROWS[r] for r in spec["rows"]}}
    (OUT / f"{suite}.json").write_text(json.dumps(report, indent=2))


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "minigrid", int(sys.argv[2]) if len(sys.argv) > 2 else 2)
