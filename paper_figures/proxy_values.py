"""Fig. ``figure:evolution-values``: the proxy Q of the human's and the novice's actions over training, for
PVP and for the CQL objective of §4.2 (``pvp-cql``).

At every evaluation the trainer logs the mean Q(s, a_h) (``q_behavior``: at a takeover the applied action
is the human's) and Q(s, a_n) (``q_novice``) over recent human-involved transitions (``eval.csv``). The
paper's claim (§4.2, appendix): PVP's values stay bounded (±1 targets) and apart, while CQL's grow in
magnitude, so that the two are hard to tell apart relative to their size. Runs: those of the ablation table
(highway and minigrid-fourroom; the same run ids, run once). Writes ``proxy_values.{csv,md,png,pdf}``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from paper_figures import _common as c

LABEL = "figure:evolution-values"
TITLE = "Proxy values Q(s, a) of the human's and the novice's actions during training"
TASKS = ("highway", "minigrid-fourroom")
ALGOS = ("pvp", "pvp-cql")


def _stats(curves: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for (task, algo, step), g in curves.groupby(["task", "algo", "step"]):
        row = {"task": task, "algo": algo, "step": step, "n_seeds": len(g)}
        for q in ("q_behavior", "q_novice"):
            row[f"{q}_mean"], row[f"{q}_low"], row[f"{q}_high"] = c.bootstrap_ci(g[q])
        rows.append(row)
    return pd.DataFrame(rows)


def summarise(stats: pd.DataFrame) -> tuple[pd.DataFrame, list[str]]:
    """Per (task, algo) at the last evaluation: the two values, their gap, the largest magnitude and the
    gap relative to it; and the verdicts on the claim."""
    rows, verdicts = [], []
    for (task, algo), g in stats.groupby(["task", "algo"]):
        last = g.sort_values("step").iloc[-1]
        qh, qn = last.q_behavior_mean, last.q_novice_mean
        mag = float(np.nanmax(np.abs(g[["q_behavior_mean", "q_novice_mean"]].to_numpy()))) if len(g) else np.nan
        rows.append({"task": task, "algo": algo, "step": int(last.step), "Q(s, a_h)": round(float(qh), 3),
                     "Q(s, a_n)": round(float(qn), 3), "gap": round(float(qh - qn), 3),
                     "max |Q| over training": round(mag, 3), "gap / max |Q|": round(float((qh - qn) / mag), 3)
                     if mag else np.nan})
    table = pd.DataFrame(rows)
    for task in TASKS:
        t = table[table.task == task].set_index("algo")
        if not set(ALGOS) <= set(t.index):
            continue
        pvp, cql = t.loc["pvp"], t.loc["pvp-cql"]
        larger = cql["max |Q| over training"] > pvp["max |Q| over training"]
        verdicts.append(f"{task}: max |Q| PVP {pvp['max |Q| over training']} vs CQL {cql['max |Q| over training']}, "
                        f"relative gap PVP {pvp['gap / max |Q|']} vs CQL {cql['gap / max |Q|']}; PVP Q(s,a_h) > "
                        f"Q(s,a_n): {pvp['gap'] > 0}; claim (CQL's values larger in magnitude) "
                        + ("reproduces" if larger else "does not reproduce"))
    return table, verdicts


def _plot(stats: pd.DataFrame, out: Path) -> list[Path]:
    fig = c.new_figure((4.5 * len(TASKS), 3.6))
    axes = fig.subplots(1, len(TASKS), squeeze=False)[0]
    styles = {"pvp": "-", "pvp-cql": "--"}
    for ax, task in zip(axes, TASKS, strict=True):
        for algo, g in stats[stats.task == task].groupby("algo"):
            g = g.sort_values("step")
            for q, color, who in (("q_behavior", "tab:orange", "human a_h"), ("q_novice", "tab:blue", "novice a_n")):
                ax.plot(g.step, g[f"{q}_mean"], styles.get(algo, ":"), color=color, marker="o", ms=3,
                        label=f"{algo}: Q(s, {who})")
                ax.fill_between(g.step, g[f"{q}_low"], g[f"{q}_high"], color=color, alpha=0.15, lw=0)
        ax.axhline(0, color="k", lw=0.5)
        ax.set_yscale("symlog", linthresh=1.0)  # PVP's values lie in [-1, 1]; CQL's can grow by orders
        ax.set(title=task, xlabel="training step", ylabel="proxy Q (mean over recent takeovers)")
        c.band_legend(ax, fontsize=7)
    c.title(fig, TITLE, f"lines: mean over seeds; shaded: {c.BAND}")
    return c.save_figure(fig, out / "proxy_values.png")


def make(out: Path, quick: bool = False, full: bool = False, runs_dir: Path | None = None) -> list[Path]:
    """Run (or reuse) PVP and PVP w/ CQL; plot and tabulate their proxy values over training."""
    level = c.tier(quick, full)
    dirs: list[Path] = []
    for task in TASKS:
        dirs += c.done_dirs(c.run_grid(task, ALGOS, level, runs_dir))
    stats = _stats(c.curves(dirs))
    stats.to_csv(out / "proxy_values_curves.csv", index=False)
    table, verdicts = summarise(stats)
    notes = [*verdicts, "budgets: " + ", ".join(f"{t} {c.budget_text(t, level)}" for t in TASKS),
             f"commit {c.commit()}; per-evaluation values: proxy_values_curves.csv"]
    return (c.write_outputs(out, "proxy_values", table, f"{TITLE} ({level} budget)",
                            [*notes, f"the paper's figure {LABEL}"]) + _plot(stats, out)
            + [out / "proxy_values_curves.csv"])
