"""Learning curves (paper Fig. 3 style): test success of PVP and its RL counterpart over steps,
mean ± std over seeds, and PVP's takeover rate over training.

Uses the runs of ``bench/learning.py`` (``bench/results/learning``) when they are complete;
otherwise trains them here: the full budget is issue 4's (10K steps on minigrid-tworoom, 3 seeds;
hours on 2 CPU cores), ``--quick`` trains minigrid-empty for 800 steps with 4 gradient steps per
step instead of 32 (a reduced schedule, stated in the figure's file name).
"""

from __future__ import annotations

import sys
from pathlib import Path

from tqdm import tqdm

from analysis.plots import plot_intervention_rate, plot_learning_curves
from pvp_hitl.config import RunConfig
from pvp_hitl.run.trainer import train

BENCH = Path(__file__).resolve().parents[1] / "bench" / "results" / "learning"


def _runs(out: Path, quick: bool) -> tuple[list[Path], str]:
    if quick:
        task, steps, seeds, learner, tag = "minigrid-empty", 800, (0, 1), {"gradient_steps": 4}, "quick"
    else:
        task, steps, seeds, learner, tag = "minigrid-tworoom", 10_000, (0, 1, 2), {}, "full"
    dirs = []
    bar = tqdm(total=2 * len(seeds), desc="learning curves", unit="run", file=sys.stderr, dynamic_ncols=True)
    for algo in ("pvp", "dqn"):
        for seed in seeds:
            bench_dir = BENCH / f"{task}-{algo}-s{seed}"
            if not quick and (bench_dir / "summary.json").exists():
                dirs.append(bench_dir)
                bar.update(1)
                continue
            run = out / "runs" / f"{task}-{algo}-{tag}-s{seed}"
            if not (run / "summary.json").exists():
                cfg = RunConfig.from_dict({"task": task, "algo": algo, "steps": steps, "seed": seed,
                                           "learner": learner, "eval": {"every": steps // 8, "episodes": 20},
                                           "run": {"progress": False}})
                train(cfg, run)
            dirs.append(run)
            bar.update(1)
    bar.close()
    return dirs, f"{task}-{tag}"


def make(out: Path, quick: bool = False) -> list[Path]:
    runs, name = _runs(out, quick)
    curves = plot_learning_curves(runs, out / f"learning_curves_{name}.png", metric="success_rate", group_by="algo")
    pvp_runs = [r for r in runs if "-pvp-" in r.name]
    takeover = plot_intervention_rate(pvp_runs, out / f"takeover_rate_{name}.png")
    return [curves, takeover]
