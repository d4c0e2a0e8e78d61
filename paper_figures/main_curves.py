"""Fig. ``figure:main-result``: test success against total environment steps, PVP against its RL
counterpart (TD3; DQN on MiniGrid), with the simulated human's data usage beneath.

Tasks: minigrid-tworoom, minigrid-fourroom, highway, metadrive, each at the tier's budget
(:data:`paper_figures._common.BUDGETS`); mean and 95 % bootstrap band over seeds. The MetaDrive panel also
shows the committed 40K-step PVP runs of ``bench/results`` (too expensive to rerun here; no TD3 bench run
exists). Also the IQM of the final test success over every (task, seed) per algorithm family with its
bootstrap interval, and a performance profile. Writes ``main_curves.{csv,md,png,pdf}`` and
``main_curves_profile.{png,pdf}``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.ticker import FuncFormatter

from analysis.runs import load_run
from paper_figures import _common as c
from paper_figures import bench_runs
from paper_figures.paper_numbers import MAIN_RESULT_CLAIMS, MAIN_RESULT_LABEL

TASKS = {"minigrid-tworoom": "dqn", "minigrid-fourroom": "dqn", "highway": "td3", "metadrive": "td3"}
COLORS = {"pvp": "tab:red", "td3": "tab:blue", "dqn": "tab:blue", "pvp bench 40K (idm-guard)": "tab:purple",
          "pvp bench 40K (ppo teacher)": "tab:green", "pvp bench 40K (idm-guard v2)": "tab:orange",
          "pvp bench 10K": "darkred", "dqn bench 10K": "navy", "pvp bench 30K": "darkred", "td3 bench 30K": "navy",
          "td3 bench 300K": "tab:cyan"}
# (task, PVP's bench label, the RL bench label) compared at the learning benchmark's budgets
BENCH_PAIRS = [("minigrid-tworoom", "pvp bench 10K", "dqn bench 10K"), ("highway", "pvp bench 30K", "td3 bench 30K"),
               ("highway", "pvp bench 30K", "td3 bench 300K")]


def _band(frame: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for (task, algo, step), g in frame.groupby(["task", "algo", "step"]):
        m, lo, hi = c.bootstrap_ci(g["value"])
        rows.append({"task": task, "algo": algo, "step": step, "n_seeds": len(g), "success_mean": m,
                     "success_low": lo, "success_high": hi, "human_rate_mean": g["human_rate"].mean()})
    return pd.DataFrame(rows)


TITLE = "PVP against its RL counterpart (TD3; DQN on MiniGrid) with a simulated human"


def _plot(band: pd.DataFrame, out: Path, level: str) -> list[Path]:
    """Success (top) and PVP's takeover rate (bottom) per task; this tier's runs drawn bold over the thin
    committed bench curves, on a log step axis where the tier's budget is under 1/20 of the bench's."""
    fig = c.new_figure((4.0 * len(TASKS), 5.8))
    axes = fig.subplots(2, len(TASKS), sharex="col", height_ratios=[2, 1], squeeze=False)
    for j, (task, rl) in enumerate(TASKS.items()):
        top, bottom = axes[0][j], axes[1][j]
        here = band[band.task == task]
        for algo, g in here.groupby("algo"):
            g = g.sort_values("step")
            color, ours = COLORS.get(algo, "gray"), algo in ("pvp", rl)
            style = {"marker": "o", "ms": 6 if ours else 2, "lw": 2.0 if ours else 1.0, "zorder": 4 if ours else 2}
            label = f"{algo}, {level} tier (n={g.n_seeds.max()})" if ours else f"{algo} (n={g.n_seeds.max()})"
            top.plot(g.step, g.success_mean, color=color, label=label, **style)
            top.fill_between(g.step, g.success_low, g.success_high, color=color, alpha=0.2, lw=0)
            if algo == "pvp":
                bottom.plot(g.step, g.human_rate_mean, color=color, label="PVP takeover rate", **style)
        mine = here[here.algo.isin(("pvp", rl))].step
        log = bool(len(mine)) and mine.max() > 0 and here.step.max() > 20 * mine.max()
        top.set(title=f"{task} ({c.budget_text(task, level)})", ylabel="test success", ylim=(-0.02, 1.02))
        c.band_legend(top, fontsize=7)
        bottom.set(xlabel="total environment steps" + (" (log scale)" if log else ""), ylabel="human data / total",
                   ylim=(-0.02, 1.02))
        if log:
            bottom.set_xscale("log")
        else:
            bottom.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x / 1000:g}K" if x >= 1000 else f"{x:g}"))
    c.title(fig, f"{TITLE} ({level} budget)", f"bold: this tier's runs; thin: committed bench runs; lines: mean over "
            f"seeds; shaded: {c.BAND}")
    return c.save_figure(fig, out / "main_curves.png")


def _profile(final: pd.DataFrame, out: Path) -> list[Path]:
    fig = c.new_figure((5.0, 3.5))
    ax = fig.subplots()
    taus = np.linspace(0, 1, 101)
    for family, g in final.groupby("family"):
        x = g["value"].to_numpy()
        ax.plot(taus, [(x > t).mean() for t in taus], label=f"{family} ({len(x)} runs)")
    ax.set(xlabel="test success τ", ylabel="fraction of runs with success > τ",
           title="Performance profile: final test success over every task and seed")
    ax.legend()
    return c.save_figure(fig, out / "main_curves_profile.png")


def _bench_rows(learning: pd.DataFrame) -> list[dict]:
    """The table's rows at the learning benchmark's budgets: final test success of the committed bench runs."""
    rows = []
    if learning.empty:
        return rows
    final = learning[learning.step == learning.groupby(["task", "algo", "seed"])["step"].transform("max")]
    for task, ours, theirs in BENCH_PAIRS:
        f = final[final.task == task]
        pvp, base = f[f.algo == ours], f[f.algo == theirs]
        if pvp.empty or base.empty:
            continue
        order = c.compare(pvp["value"], base["value"])
        budget = f"bench: PVP {ours.split()[-1]} x {len(pvp)} seeds, RL {theirs.split()[-1]} x {len(base)}"
        verdict = "reproduces" if order == "better" else "does not" if order in ("worse", "tied") or \
            order.startswith(("lower", "equal")) else "reproduces (1 seed)"
        rows.append({"task": task, "budget": budget, "PVP final test success": c.fmt_ci(*c.bootstrap_ci(pvp["value"])),
                     "RL": theirs.split()[0], "RL final test success": c.fmt_ci(*c.bootstrap_ci(base["value"])),
                     "PVP takeover rate": c.fmt_ci(*c.bootstrap_ci(pvp["human_rate"])), "PVP vs RL (95 % CIs)": order,
                     "paper's claim": MAIN_RESULT_CLAIMS["minigrid" if task.startswith("minigrid") else "metadrive"],
                     "verdict (PVP above RL)": verdict})
    return rows


def make(out: Path, quick: bool = False, full: bool = False, runs_dir: Path | None = None) -> list[Path]:
    """Run PVP and the RL counterpart on the four tasks; write the curves, their table and the plots."""
    level = c.tier(quick, full)
    dirs: list[Path] = []
    failed: list[str] = []
    for task, rl in TASKS.items():
        frame = c.run_grid(task, ["pvp", rl], level, runs_dir)
        dirs += c.done_dirs(frame)
        failed += [f"{a} s{s} on {task}: {e}" for a, s, e, st in
                   zip(frame.algo, frame.seed, frame.error, frame.status, strict=True) if st != "done"]
    curves = c.curves(dirs)
    learning = bench_runs.bench_learning_curves()
    bench = pd.concat([bench_runs.bench_metadrive_curves(), learning], ignore_index=True)
    band = _band(pd.concat([curves, bench], ignore_index=True))
    paths = _plot(band, out, level)
    final = curves[curves.step == curves.groupby(["task", "algo", "seed"])["step"].transform("max")].copy()
    final["family"] = np.where(final.algo == "pvp", "PVP", "RL (TD3/DQN)")
    paths += _profile(final, out)
    rows, notes = [], []
    runs = [load_run(d) for d in dirs]
    for task, rl in TASKS.items():
        f = final[final.task == task]
        pvp, base = f[f.algo == "pvp"]["value"], f[f.algo == rl]["value"]
        human = [r.steps["intervene"].mean() for r in runs if r.config["task"] == task and r.config["algo"] == "pvp"]
        order = c.compare(pvp, base)
        rows.append({"task": task, "budget": c.budget_text(task, level), "PVP final test success": c.fmt_ci(
            *c.bootstrap_ci(pvp)), "RL": rl, "RL final test success": c.fmt_ci(*c.bootstrap_ci(base)),
            "PVP takeover rate": c.fmt_ci(*c.bootstrap_ci(human)), "PVP vs RL (95 % CIs)": order,
            "paper's claim": MAIN_RESULT_CLAIMS["metadrive" if task in ("metadrive", "highway") else "minigrid"],
            "verdict (PVP above RL)": "reproduces" if order == "better" else "not comparable (1 seed)"
            if "1 seed" in order else "does not at this budget"})
    rows += _bench_rows(learning)
    for family in ("PVP", "RL (TD3/DQN)"):
        x = final[final.family == family]["value"]
        notes.append(f"IQM of the final test success over all tasks and seeds, {family}: "
                     f"{c.fmt_ci(*c.bootstrap_ci(x, statistic=c.iqm))} ({len(x)} runs; scipy bootstrap)")
    for task, label, names, how in bench_runs.sources(pd.concat(
            [bench_runs.metadrive_runs(), bench_runs.learning_runs(bench_runs.MAIN_SUITES)], ignore_index=True)):
        notes.append(f"{task} panel, '{label}': bench/results/{{{', '.join(names)}}}, made by `{how}`")
    notes += [f"run failed: {f}" for f in failed]
    band.to_csv(out / "main_curves_band.csv", index=False)
    notes.append(f"commit {c.commit()}; per-step curve values: main_curves_band.csv")
    notes.append(f"the paper's figure {MAIN_RESULT_LABEL}")
    return paths + c.write_outputs(out, "main_curves", pd.DataFrame(rows),
                                   f"Final test success: {TITLE} ({level} budget)", notes) \
        + [out / "main_curves_band.csv"]
