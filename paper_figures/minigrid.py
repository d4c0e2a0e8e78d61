"""Fig. ``fig:minigrid-extra`` (appendix): PVP against DQN on MiniGrid Empty-Random-6x6, TwoRooms and
FourRooms; test success against environment steps, mean and 95 % bootstrap band over seeds, with the
takeover rate of PVP beneath. The paper's claim: PVP solves all three while vanilla DQN fails (within
PVP's budget). TwoRooms and FourRooms are the runs of ``main_curves`` (same ids, run once).
Writes ``minigrid.{csv,md,png,pdf}``.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from paper_figures import _common as c

LABEL = "fig:minigrid-extra"
TITLE = "MiniGrid: PVP against DQN with a simulated human"
TASKS = ("minigrid-empty", "minigrid-tworoom", "minigrid-fourroom")
ALGOS = ("pvp", "dqn")


def _plot(curves: pd.DataFrame, out: Path, level: str) -> list[Path]:
    fig = c.new_figure((4.0 * len(TASKS), 5.0))
    axes = fig.subplots(2, len(TASKS), sharex="col", height_ratios=[2, 1], squeeze=False)
    for j, task in enumerate(TASKS):
        for algo, color in zip(ALGOS, ("tab:red", "tab:blue"), strict=True):
            g = curves[(curves.task == task) & (curves.algo == algo)]
            if g.empty:
                continue
            band = [(step, *c.bootstrap_ci(s.value), s.human_rate.mean()) for step, s in g.groupby("step")]
            step, m, lo, hi, human = zip(*band, strict=True)
            axes[0][j].plot(step, m, marker="o", ms=3, color=color, label=f"{algo} (n={g.seed.nunique()})")
            axes[0][j].fill_between(step, lo, hi, color=color, alpha=0.2, lw=0)
            if algo == "pvp":
                axes[1][j].plot(step, human, marker="o", ms=3, color=color)
        axes[0][j].set(title=f"{task} ({c.budget_text(task, level)})", ylabel="test success", ylim=(-0.02, 1.02))
        c.band_legend(axes[0][j], fontsize=7)
        axes[1][j].set(xlabel="environment steps", ylabel="PVP takeover rate", ylim=(-0.02, 1.02))
    c.title(fig, f"{TITLE} ({level} budget)", f"lines: mean over seeds; shaded: {c.BAND}")
    return c.save_figure(fig, out / "minigrid.png")


def make(out: Path, quick: bool = False, full: bool = False, runs_dir: Path | None = None) -> list[Path]:
    """Run PVP and DQN on the three MiniGrid tasks; write their curves and the final-success table."""
    level = c.tier(quick, full)
    dirs: list[Path] = []
    for task in TASKS:
        dirs += c.done_dirs(c.run_grid(task, ALGOS, level, runs_dir))
    curves = c.curves(dirs)
    paths = _plot(curves, out, level)
    rows, notes = [], []
    for task in TASKS:
        g = curves[curves.task == task]
        final = g[g.step == g.step.max()]
        pvp, dqn = final[final.algo == "pvp"].value, final[final.algo == "dqn"].value
        first = g[(g.algo == "pvp")].groupby("step").value.mean()
        solved = first[first >= 0.9]
        order = c.compare(pvp, dqn)
        rows.append({"task": task, "budget": c.budget_text(task, level),
                     "PVP final test success": c.fmt_ci(*c.bootstrap_ci(pvp)),
                     "DQN final test success": c.fmt_ci(*c.bootstrap_ci(dqn)), "PVP vs DQN": order,
                     "PVP mean success >= 0.9 first at step": int(solved.index[0]) if len(solved) else "never",
                     "paper": "PVP solves it, DQN fails"})
        notes.append(f"{task}: PVP {pvp.mean():.2f} vs DQN {dqn.mean():.2f} ({order}) -> "
                     + ("reproduces" if order == "better" and pvp.mean() >= 0.9 else
                        "partly (PVP better, not solved)" if order == "better" else
                        "does not reproduce at this budget"))
    notes += ["better: disjoint 95 % bootstrap CIs over seeds", f"commit {c.commit()}"]
    if level == "quick":
        notes.append("quick tier: 2 gradient steps per environment step instead of appendix F's 32")
    return paths + c.write_outputs(out, "minigrid", pd.DataFrame(rows), f"{TITLE} ({level} budget)",
                                   [*notes, f"the paper's figure {LABEL}"])
