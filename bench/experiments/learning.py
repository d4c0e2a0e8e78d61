"""Learning benchmark of issues 4, 15 and 16: PVP with a perfect simulated human against the RL baselines.

    python bench/experiments/learning.py minigrid          # PVP vs DQN (both ε schedules), minigrid-tworoom, 10K x 3
    python bench/experiments/learning.py highway           # PVP vs TD3 on highway (issue 16), 30K steps, 3 seeds
    python bench/experiments/learning.py highway-hl        # HG-DAgger, IWR, HACO on highway (issue 21), 30K, 3 seeds
    python bench/experiments/learning.py highway-td3-300k  # TD3 on highway, 300K steps, seed 0 (long; background)
    python bench/experiments/learning.py highway-easy      # the earlier highway (now highway-easy), 30K steps, 3 seeds
    python bench/experiments/learning.py minigrid 1 --rows pvp --out DIR   # one row, one worker, into DIR

Runs go to ``bench/results/learning/<task>-<row>[-<K>k]-s<seed>`` (the budget is in the name of the
suites added with issue 16, so that the 30K and 300K TD3 runs do not share a directory); a finished
run (with its ``summary.json``) is not run again and an unfinished one resumes from its checkpoint, so
a killed benchmark continues where it stopped. Prints, as medians over seeds, the final test success
and the test success of the checkpoint selected on the validation seeds (``best_eval``: never a
maximum over test), the human data usage and the training crash events; writes
``bench/results/learning/<suite>.json``, and a ``provenance.json`` into each finished run that has none
(label ``"<algo> bench <K>K"``, what ``paper_figures/bench_runs.py`` finds the runs by).

The DQN baseline runs under both ε-greedy schedules of issue 15 (fix 7): ``dqn-appendix``, appendix
F's table read literally (ε 0 → 0.05 over 30 %), and ``dqn-standard`` (1.0 → 0.05 over 10 %).
"""

from __future__ import annotations

import json
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

# row name -> (algo, learner overrides)
ROWS = {
    "pvp": ("pvp", {}),
    "dqn-appendix": ("dqn", {"exploration_schedule": "appendix"}),
    "dqn-standard": ("dqn", {"exploration_schedule": "standard"}),
    "td3": ("td3", {}),
    "hg-dagger": ("hg-dagger", {}),
    "iwr": ("iwr", {}),
    "haco": ("haco", {}),
}
SUITES = {
    "minigrid": {"task": "minigrid-tworoom", "rows": ["pvp", "dqn-appendix", "dqn-standard"], "steps": 10_000,
                 "eval_every": 1000, "eval_episodes": 50, "seeds": (0, 1, 2), "budget_in_name": False},
    "highway": {"task": "highway", "rows": ["pvp", "td3"], "steps": 30_000, "eval_every": 15_000,
                "eval_episodes": 50, "seeds": (0, 1, 2), "budget_in_name": True},
    "highway-hl": {"task": "highway", "rows": ["hg-dagger", "iwr", "haco"], "steps": 30_000, "eval_every": 15_000,
                   "eval_episodes": 50, "seeds": (0, 1, 2), "budget_in_name": True},
    "highway-td3-300k": {"task": "highway", "rows": ["td3"], "steps": 300_000, "eval_every": 50_000,
                         "eval_episodes": 50, "seeds": (0,), "budget_in_name": True},
    "highway-easy": {"task": "highway-easy", "rows": ["pvp", "td3"], "steps": 30_000, "eval_every": 5000,
                     "eval_episodes": 20, "seeds": (0, 1, 2), "budget_in_name": False},
}
OUT = ROOT / "bench" / "results" / "learning"
#: a row's name in its runs' label where it is not its algo (appendix F's DQN schedule is the figures' DQN)
LABEL = {"dqn-appendix": "dqn"}


def run_dir(spec: dict, row: str, seed: int, out: Path = OUT) -> Path:
    """The run directory of one (suite, row, seed)."""
    budget = f"-{spec['steps'] // 1000}k" if spec["budget_in_name"] else ""
    return out / f"{spec['task']}-{row}{budget}-s{seed}"


def _run(args: tuple[str, str, int, int, int, int, str]) -> dict:
    from pvp_hitl.config import RunConfig
    from pvp_hitl.run.trainer import resume, train

    task, row, seed, steps, every, episodes, out = args
    algo, learner = ROWS[row]
    out = Path(out)
    if (out / "summary.json").exists():
        return json.loads((out / "summary.json").read_text())
    if (out / "config.toml").exists():
        return resume(out)
    cfg = RunConfig.from_dict({"task": task, "algo": algo, "steps": steps, "seed": seed, "learner": learner,
                               "eval": {"every": every, "episodes": episodes}, "run": {"progress": False}})
    return train(cfg, out)


def main(suite: str, workers: int = 2, out: Path = OUT, rows: list[str] | None = None) -> dict:
    """Run (or resume) every run of ``suite`` (only ``rows``, if given) into ``out``, print the medians and
    write the suite JSON there."""
    if suite not in SUITES:
        raise ValueError(f"unknown suite {suite!r}; known: {', '.join(SUITES)}")
    spec = SUITES[suite]
    seeds = spec["seeds"]
    jobs = [(spec["task"], row, seed, spec["steps"], spec["eval_every"], spec["eval_episodes"],
             str(run_dir(spec, row, seed, out))) for seed in seeds for row in rows or spec["rows"]]
    with ProcessPoolExecutor(workers) as pool:
        summaries = list(pool.map(_run, jobs))
    from _common import record_provenance

    for (_task, row, *_rest, run), s in zip(jobs, summaries, strict=True):
        if not (Path(run) / "provenance.json").exists():
            record_provenance(Path(run), label=f"{LABEL.get(row, row)} bench {s['total_steps'] // 1000}K",
                              experiment="learning", suite=suite)
    rows: dict[str, list[dict]] = {}
    for (_task, row, seed, *_), s in zip(jobs, summaries, strict=True):
        rows.setdefault(row, []).append({
            "seed": seed, "final_test_success": s["final_eval"]["success_rate"],
            "val_selected_test_success": s["best_eval"]["success_rate"], "val_selected_step": s["best_eval"]["step"],
            "final_route_completion": s["final_eval"]["route_completion"], "human_rate": s["intervention_rate"],
            "crash_events": s.get("crash_events", s["total_safety_cost"]), "cost_steps": s["total_safety_cost"],
            "train_success": s["train_success_rate"], "steps_per_second": s["steps_per_second"]})
    report: dict = {}
    print(f"{spec['task']}, {spec['steps']} steps, seeds {seeds} (medians; test = {spec['eval_episodes']} test "
          f"episodes; 'val-selected' = the test success of the evaluation best on the validation seeds)")
    print(f"{'row':14s} {'final test':>10s} {'val-selected test':>17s} {'human rate':>10s} {'crash events':>12s}")
    for row, runs in rows.items():
        med = {k: statistics.median(r[k] for r in runs) for k in runs[0] if k != "seed"}
        report[row] = {"median": med, "runs": runs}
        print(f"{row:14s} {med['final_test_success']:10.3f} {med['val_selected_test_success']:17.3f} "
              f"{med['human_rate']:10.3f} {med['crash_events']:12.1f}")
    if "pvp" in report and "td3" in report and report["td3"]["median"]["crash_events"] > 0:
        ratio = report["pvp"]["median"]["crash_events"] / report["td3"]["median"]["crash_events"]
        report["pvp_over_td3_crash_events"] = ratio
        print(f"PVP / TD3 training crash events (medians): {ratio:.3f}")
    report["spec"] = {**spec, "seeds": list(seeds), "rows": {r: ROWS[r] for r in rows or spec["rows"]}}
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{suite}.json").write_text(json.dumps(report, indent=2))
    return report


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("suite", nargs="?", default="minigrid", choices=sorted(SUITES))
    parser.add_argument("workers", nargs="?", type=int, default=2)
    parser.add_argument("--out", type=Path, default=OUT, help="the directory of the suite's run directories")
    parser.add_argument("--rows", nargs="*", help="only these rows of the suite")
    a = parser.parse_args()
    main(a.suite, a.workers, a.out, a.rows)
