"""The intent-violation bound of appendix D checked over the simulated human's parameters.

For each of ε, κ and the reaction delay (the others at 0), a random novice shares control with the
simulated human on MiniGrid two-room; the discounted intent violation S (with its 99% interval) is
plotted against the bound from the human's parameters (κ + εψ)/(1 − γ), the bound with the
effective miss rate, and the measured bounds under both weightings. Writes ``bound_<param>.png``
(and PDF), ``bound_sweep.csv`` (one row per rollout) and ``bound_sweep.md``: per parameter value, the
verdicts of the tight (per-step) check and of the stated bound over the seeds. The claim (appendix D):
with a human of miss rate ε and false-takeover rate κ the discounted intent violation is at most
(κ + εψ)/(1 − γ); the sweep shows where it holds and that a reaction delay breaks the nominal bound.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from analysis.bound import check
from analysis.plots import plot_bound_sweep
from analysis.tables import reports_frame
from paper_figures._common import FIVE, commit, write_outputs
from pvp_hitl.envs.rollout import rollout_log
from pvp_hitl.tasks import make_task
from runlog.progress import progress

TASK = "minigrid-tworoom"
GAMMA = 0.99
GRID = {"epsilon": [0.0, 0.1, 0.2, 0.3, 0.5], "kappa": [0.0, 0.1, 0.2, 0.3, 0.5], "delay": [0, 1, 2, 3, 5]}


def verdict_table(table: pd.DataFrame) -> pd.DataFrame:
    """Per (parameter, value): seeds, mean S, the nominal bound, and the count of each verdict."""
    rows = []
    for (param, value), g in table.groupby(["param", "value"], sort=False):
        row = {"param": param, "value": value, "seeds": len(g),
               "S (discounted, mean)": round(g["discounted_S"].mean(), 4),
               "bound (kappa + eps psi)/(1 - gamma)": round(g["discounted_bound_params"].mean(), 4)}
        for name in ("tight", "stated"):
            counts = g[f"{name}_verdict"].fillna("none").value_counts()
            row[f"{name} verdicts"] = ", ".join(f"{k} {v}" for k, v in counts.items())
        row["tight attributed to"] = ", ".join(sorted(set(g["tight_attributed_to"].dropna().astype(str))))
        rows.append(row)
    return pd.DataFrame(rows)


def make(out: Path, quick: bool = False, full: bool = False, runs_dir: Path | None = None) -> list[Path]:
    """Sweep ε, κ and the delay; write the plots, the per-rollout CSV and the verdict table (``runs_dir``
    is unused: rollouts of a random novice, no training runs)."""
    steps, seeds = (800, (0,)) if quick else (20_000, FIVE) if full else (3000, FIVE)  # a cheap task: 5 seeds
    frames, paths = [], []
    horizon = make_task(TASK).max_episode_steps  # the range of the bound's tests
    bar = progress(sum(len(v) for v in GRID.values()) * len(seeds), desc="bound sweep", unit="log", enabled=True)
    for param, values in GRID.items():
        reports, rows = [], []
        for value in values:
            for seed in seeds:
                human = {"epsilon": 0.0, "kappa": 0.0, "delay": 0, param: value}
                log = rollout_log(TASK, human=human, novice="random", steps=steps, seed=seed)
                reports.append(check(log, gamma=GAMMA, epsilon=human["epsilon"], kappa=human["kappa"],
                                     horizon=horizon))
                rows.append({"param": param, "value": value, "seed": seed, **human})
                bar.update(1)
        frame = pd.concat([pd.DataFrame(rows), reports_frame(reports).drop(columns=["epsilon", "kappa", "delay"])],
                          axis=1)
        frames.append(frame)
        others = ", ".join(f"{k} = 0" for k in GRID if k != param)
        png = plot_bound_sweep(frame, param, out / f"bound_{param}.png",
                               context=f"{TASK}, a random novice, {len(seeds)} seed{'s' if len(seeds) > 1 else ''} x "
                                       f"{steps} steps per value\nthe other parameters: {others}; γ = {GAMMA}")
        paths += [png, png.with_suffix(".pdf")]
    bar.close()
    table = pd.concat(frames, ignore_index=True)
    table.to_csv(out / "bound_sweep.csv", index=False)
    verdicts = verdict_table(table)
    md = write_outputs(out, "bound_verdicts", verdicts, f"Appendix D bound on {TASK} ({steps} steps x {len(seeds)} "
                       "seeds per value, random novice)", [f"commit {commit()}", "per-rollout rows: bound_sweep.csv"])
    return [*paths, out / "bound_sweep.csv", *md]
