"""Table ``tab:carla-exp-ablation``: PVP and its ablations (w/o BB, w/o NB, w/ CQL, w/o TD, w/ reward) on
highway and minigrid-fourroom, beside the paper's CARLA numbers (w/o TD is not in the CARLA table: its
paper value is Table ``tab:comparing-hl-methods``'s MetaDrive row).

Columns as in the paper: human data, test route completion, test success (mean [95 % bootstrap CI]
over seeds), and each ablation's drop in test success from PVP with its ordering. MiniGrid has no route,
so its route completion is the success (the task reports 1 at the goal). Writes
``table_ablations.{csv,md,png,pdf}``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from paper_figures import _common as c
from paper_figures.paper_numbers import ABLATION_FALLBACK, TABLE_ABLATIONS, TABLE_ABLATIONS_LABEL, TABLE_METHODS

ALGOS = ("pvp", "pvp-no-bb", "pvp-no-nb", "pvp-cql", "pvp-no-td", "pvp-reward")
TASKS = ("highway", "minigrid-fourroom")


def _paper(algo: str) -> dict[str, str]:
    if algo in TABLE_ABLATIONS:
        p = TABLE_ABLATIONS[algo]
        return {"paper: human data": f"{p['human_data'] / 1000:.1f}K", "paper: route completion":
                f"{p['route_completion']:g}", "paper: success": f"{p['success']:g}",
                "paper: source": TABLE_ABLATIONS_LABEL + " (CARLA)"}
    p = TABLE_METHODS[algo]
    return {"paper: human data": f"{p['human_data'] / 1000:.1f}K", "paper: route completion": "–",
            "paper: success": f"{p['success']:g}", "paper: source": ABLATION_FALLBACK[algo] + " (MetaDrive)"}


def _paper_drop(algo: str) -> float:
    src = TABLE_ABLATIONS if algo in TABLE_ABLATIONS else TABLE_METHODS
    return src["pvp"]["success"] - src[algo]["success"]


def rows_for(metrics: pd.DataFrame, task: str, budget: str) -> tuple[list[dict[str, str]], list[str]]:
    """The table rows and the verdict lines of one task."""
    rows, verdicts = [], []
    pvp = metrics[metrics.algo == "pvp"].test_success_rate
    for algo in ALGOS:
        g = metrics[metrics.algo == algo]
        if g.empty:
            continue
        drop = pvp.mean() - g.test_success_rate.mean()
        order = "–" if algo == "pvp" else c.compare(pvp, g.test_success_rate)
        rows.append({"task": task, "method": algo, "budget": budget, "seeds": str(len(g)),
                     "human data": c.fmt_ci(*c.bootstrap_ci(g.human_data_usage), digits=0),
                     "route completion": c.fmt_ci(*c.bootstrap_ci(g.test_route_completion)),
                     "success": c.fmt_ci(*c.bootstrap_ci(g.test_success_rate)),
                     "drop from PVP": "–" if algo == "pvp" else f"{drop:+.2f}", "PVP vs it": order,
                     **_paper(algo), "paper: drop from PVP": "–" if algo == "pvp" else f"{_paper_drop(algo):+.2f}"})
        if algo == "pvp-reward":  # §5.4: the reward brings no significant improvement
            ok = not (order == "worse" or order.startswith("lower"))
            verdicts.append(f"{task}: {algo} drop {drop:+.2f} (paper {_paper_drop(algo):+.2f}), PVP {order}; claim "
                            "'the reward brings no significant gain': " + ("reproduces" if ok else "does not"))
        elif algo != "pvp":
            same_sign = np.sign(drop) == np.sign(_paper_drop(algo)) and order == "better"
            verdicts.append(f"{task}: {algo} drop {drop:+.2f} (paper {_paper_drop(algo):+.2f}), PVP {order}: "
                            + ("reproduces" if same_sign else "does not reproduce at this budget"))
    return rows, verdicts


TITLE = "Ablations of PVP: test success per variant"


def _plot(metrics: pd.DataFrame, out: Path) -> list[Path]:
    fig = c.new_figure((4.5 * len(TASKS), 3.8))
    axes = fig.subplots(1, len(TASKS), squeeze=False)[0]
    for ax, task in zip(axes, TASKS, strict=True):
        g = metrics[metrics.task == task]
        c.bar_panel(ax, [(i, g[g.algo == algo].test_success_rate, "tab:red" if algo == "pvp" else "tab:gray", None)
                         for i, algo in enumerate(ALGOS)], rate=True)
        ax.set_xticks(range(len(ALGOS)), ALGOS, rotation=45, ha="right", fontsize=8)
        ax.set(title=task, ylabel="test success")
    c.title(fig, TITLE, f"bars: mean over seeds; error bars: {c.BAND}; dots: seeds")
    return c.save_figure(fig, out / "table_ablations.png")


def make(out: Path, quick: bool = False, full: bool = False, runs_dir: Path | None = None) -> list[Path]:
    """Run PVP and its ablations on highway and minigrid-fourroom; write the table beside the paper's."""
    level = c.tier(quick, full)
    frames, rows, notes = [], [], []
    for task in TASKS:
        frame = c.run_grid(task, ALGOS, level, runs_dir)
        notes += [f"{task} {a} s{s} failed: {e}" for a, s, e, st in
                  zip(frame.algo, frame.seed, frame.error, frame.status, strict=True) if st != "done"]
        m = c.per_run_metrics(c.done_dirs(frame))
        frames.append(m)
        r, v = rows_for(m, task, c.budget_text(task, level))
        rows += r
        notes += v
    notes += ["reproduces: the ablation loses test success against PVP with disjoint 95 % CIs, as in the paper "
              "(for w/ reward, the paper's claim is no significant gain: PVP not worse)",
              "paper: CARLA with a wheel and real humans; ours: simulated perfect human", f"commit {c.commit()}"]
    metrics = pd.concat(frames, ignore_index=True)
    notes.append(f"the paper's table {TABLE_ABLATIONS_LABEL}")
    return (c.write_outputs(out, "table_ablations", pd.DataFrame(rows), f"{TITLE} ({level} budget)", notes)
            + _plot(metrics, out))
