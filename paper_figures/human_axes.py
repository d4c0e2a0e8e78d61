"""Per axis of the human model, each method's success and human data against the axis' value (issue #31).

The study varies one imperfection at a time, at a first and a second value (``HUMANS`` and ``SECOND`` of
``paper_figures/studies/human_study.py``). Laid along its axis beside the perfect human, a setting says how a
method's success falls as the human gets worse, which the heatmaps of :mod:`paper_figures.human_sweep` show
only cell by cell. An axis is a category of :data:`paper_figures.human_settings.CATEGORIES` with a value:
ε, κ, the delay, σ (Gaussian action noise), the lapse length L (at κ 0.3) and fatigue (κ's end value). The
perfect human is the 0 of every axis but the lapses' (L = 1 would be i.i.d. misses at κ 0.3, which the study
does not run). A setting that changes two things at once (none in the study) is on no axis.

Writes ``human_sweep_axes.{png,pdf}`` (rows: task x {success, human data}; columns: the axes; a point per
method and value, the mean with its 95 % interval over seeds) and ``human_sweep_axes.csv``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from paper_figures import _common as c
from paper_figures.human_settings import CATEGORIES, PERFECT
from runlog.atomic import write_text

#: the axes, in figure order: category of CATEGORIES -> the x label
AXES = {"epsilon": "ε (action error rate)", "kappa": "κ (miss rate)", "delay": "delay (steps)",
        "action_noise": "σ (Gaussian action noise)", "lapse_length": "lapse length L (κ 0.3)",
        "fatigue": "fatigue: κ from 0 to"}
ZERO_IS_PERFECT = ("epsilon", "kappa", "delay", "action_noise", "fatigue")
METRICS = {"success": "test success (val-selected)", "human_data": "human data"}
COLUMNS = ["task", "steps", "algo", "axis", "value", "human", "runs",
           *(f"{m}_{s}" for m in METRICS for s in ("mean", "low", "high"))]


def axis_of(order: tuple) -> tuple[str, float] | None:
    """The (axis, value) of a setting's ``order`` (:class:`~paper_figures.human_settings.Setting`): its one part's
    category and value where that category is an axis; None for the perfect human and any other setting."""
    if len(order) != 1:
        return None
    category, value, _ = order[0]
    name = CATEGORIES[category]
    return (name, float(value)) if name in AXES else None


def axis_points(table: pd.DataFrame) -> pd.DataFrame:
    """The points of every axis from :func:`paper_figures.human_sweep.cells`' ``table`` (cells with runs):
    one row per task, budget, method, axis and value (:data:`COLUMNS`); the perfect human's cell stands at 0 on
    each axis of :data:`ZERO_IS_PERFECT` that the task's settings have."""
    ran = table[table.status == "runs"]
    rows = []
    for (task, steps), g in ran.groupby(["task", "steps"], sort=False):
        placed = [(r, axis_of(r.order)) for r in g.itertuples()]
        present = {a[0] for _, a in placed if a is not None}
        for r, a in placed:
            spots = [a] if a is not None else [(x, 0.0) for x in ZERO_IS_PERFECT if x in present] \
                if r.human == PERFECT else []
            for axis, value in spots:
                rows.append({"task": task, "steps": steps, "algo": r.algo, "axis": axis, "value": value,
                             "human": r.human, "runs": r.runs,
                             **{f"{m}_{s}": getattr(r, f"{m}_{s}") for m in METRICS for s in ("mean", "low", "high")}})
    frame = pd.DataFrame(rows, columns=COLUMNS)
    order = {a: i for i, a in enumerate(AXES)}
    return frame.sort_values(["task", "steps", "axis", "algo", "value"], key=lambda s: s.map(order)
                             if s.name == "axis" else s, kind="stable").reset_index(drop=True)


def plot(points: pd.DataFrame, out: Path, title: str, labels: dict[str, str]) -> list[Path]:
    """The figure of the module's docstring; a method with one point on an axis is drawn as a point."""
    groups = list(points.groupby(["task", "steps"], sort=False)) if len(points) else []
    axes_present = [a for a in AXES if a in set(points.axis)] or ["epsilon"]
    fig = c.new_figure((2.6 * len(axes_present) + 1.0, 2.3 * max(2 * len(groups), 1) + 1.2))
    grid = fig.subplots(max(2 * len(groups), 1), len(axes_present), squeeze=False)
    if not groups:
        grid[0, 0].text(0.5, 0.5, "no runs on an axis yet", ha="center", va="center")
        for ax in grid.flat:
            ax.set_axis_off()
    methods = list(dict.fromkeys(points.algo))
    colours = {m: f"C{i}" for i, m in enumerate(methods)}
    for i, ((task, steps), g) in enumerate(groups):
        for j, (metric, name) in enumerate(METRICS.items()):
            for k, axis in enumerate(axes_present):
                ax, h = grid[2 * i + j, k], g[g.axis == axis]
                if h.empty:
                    ax.text(0.5, 0.5, "no runs on this axis", ha="center", va="center", fontsize=8,
                            transform=ax.transAxes, color="0.4")
                for algo, m in h.groupby("algo", sort=False):
                    mean = m[f"{metric}_mean"].to_numpy(float)
                    if not np.isfinite(mean).any():
                        continue  # no human data for a no-human method
                    low, high = m[f"{metric}_low"].to_numpy(float), m[f"{metric}_high"].to_numpy(float)
                    ax.errorbar(m.value, mean, yerr=[mean - low, high - mean], color=colours[algo], marker="o",
                                ms=3.5, capsize=2.5, lw=1.2, label=labels.get(algo, algo))
                ax.set_ylim(-0.03, 1.03)
                ax.set_title(f"{task}, {steps} steps", fontsize=8)
                ax.set_xlabel(AXES[axis], fontsize=8)
                if k == 0:
                    ax.set_ylabel(name, fontsize=8)
                ax.tick_params(labelsize=7)
                ax.grid(alpha=0.3)
    handles = {lab: hd for ax in grid.flat for hd, lab in zip(*ax.get_legend_handles_labels(), strict=True)}
    if handles:
        fig.legend(handles.values(), handles.keys(), loc="outside lower center", fontsize=8, ncol=len(handles))
    fig.suptitle(f"{title}\npoints: mean [{c.INTERVAL}] over seeds; 0 on an axis is the perfect human", fontsize=9)
    return c.save_figure(fig, out / "human_sweep_axes.png")


def report(table: pd.DataFrame, out: Path, title: str, labels: dict[str, str]) -> list[Path]:
    """Write ``human_sweep_axes.{png,pdf,csv}`` for :func:`paper_figures.human_sweep.cells`' ``table``."""
    points = axis_points(table)
    files = plot(points, out, title, labels)
    files.append(write_text(out / "human_sweep_axes.csv", points.to_csv(index=False)))
    return files
