"""The intent-violation bound of appendix D checked over the simulated human's parameters.

For each of ε, κ and the reaction delay (the others at 0), a random novice shares control with the
simulated human on MiniGrid two-room; the discounted intent violation S (with its 99% interval) is
plotted against the bound from the human's parameters (κ + εψ)/(1 − γ), the bound with the
effective miss rate, and the measured bounds under both weightings. Writes ``bound_<param>.png``
and ``bound_sweep.csv``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd
from tqdm import tqdm

from analysis.bound import check
from analysis.plots import plot_bound_sweep
from analysis.tables import reports_frame
from pvp_hitl.envs.rollout import rollout_log

TASK = "minigrid-tworoom"
GAMMA = 0.99
GRID = {"epsilon": [0.0, 0.1, 0.2, 0.3, 0.5], "kappa": [0.0, 0.1, 0.2, 0.3, 0.5], "delay": [0, 1, 2, 3, 5]}


def make(out: Path, quick: bool = False) -> list[Path]:
    steps, seeds = (2000, (0, 1)) if quick else (20_000, (0, 1, 2))
    frames, paths = [], []
    bar = tqdm(total=sum(len(v) for v in GRID.values()) * len(seeds), desc="bound sweep", unit="log",
               file=sys.stderr, dynamic_ncols=True)
    for param, values in GRID.items():
        reports, rows = [], []
        for value in values:
            for seed in seeds:
                human = {"epsilon": 0.0, "kappa": 0.0, "delay": 0, param: value}
                log = rollout_log(TASK, human=human, novice="random", steps=steps, seed=seed)
                reports.append(check(log, gamma=GAMMA, epsilon=human["epsilon"], kappa=human["kappa"]))
                rows.append({"param": param, "seed": seed, **human})
                bar.update(1)
        frame = pd.concat([pd.DataFrame(rows), reports_frame(reports).drop(columns=["epsilon", "kappa", "delay"])],
                          axis=1)
        frames.append(frame)
        paths.append(plot_bound_sweep(frame, param, out / f"bound_{param}.png"))
    bar.close()
    table = pd.concat(frames, ignore_index=True)
    table.to_csv(out / "bound_sweep.csv", index=False)
    return [*paths, out / "bound_sweep.csv"]
