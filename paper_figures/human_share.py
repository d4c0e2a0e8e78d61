"""The human data over training, per method and human setting (issue #31).

:mod:`paper_figures.human_sweep` gives each run's human data in total. Whether a method stops needing the
human is in its course: a learner that has learnt what the human would do is taken over less and less, one
that has not keeps the human in control to the end. Each run's ``human_share.csv`` (written once by
``paper_figures/studies/collect.py`` from its ``steps.csv``: :func:`analysis.metrics.human_share`, the log in
10 windows) gives, per window, the fraction of steps in human control and ε̂, the fraction of those
human-control steps whose human action violates the intent. A run without that file but with its
``steps.csv`` (the quick tier's, a user's sweep) is cut the same way here; a run with neither (its log was
never on the collecting machine) is left out, and the counts say how many runs each curve has.

Writes ``human_sweep_share.{png,pdf}`` (per task, a panel per human setting: each method's human share
against the training step, the mean over seeds with its 95 % interval as a band) and
``human_sweep_share.csv`` (those points, with ε̂ beside them), and returns the markdown of the first and
last windows per method and setting for ``human_sweep.md``.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from paper_figures import _common as c
from paper_figures.human_settings import setting_order
from runlog.atomic import write_text

FILE = "human_share.csv"
WINDOWS = 10  # the windows of a run's log in FILE
KEYS = ["task", "steps", "algo", "human"]
COLUMNS = [*KEYS, "window", "step_end", "runs", *(f"{m}_{s}" for m in ("human_share", "human_violation")
                                                   for s in ("mean", "low", "high"))]


def run_share(run_dir: Path) -> pd.DataFrame | None:
    """The run's human share over training: its ``human_share.csv``, else its ``steps.csv`` in
    :data:`WINDOWS` windows (:func:`analysis.metrics.human_share`), else None."""
    from analysis.metrics import SHARE_COLUMNS, human_share

    if (run_dir / FILE).is_file():
        return pd.read_csv(run_dir / FILE)
    if (run_dir / "steps.csv").is_file():
        return human_share(pd.read_csv(run_dir / "steps.csv", usecols=list(SHARE_COLUMNS)), WINDOWS)
    return None


def share_points(runs: pd.DataFrame) -> pd.DataFrame:
    """Per task, budget, method, human setting and window: the mean human share and ε̂ over the runs of
    ``runs`` (:func:`paper_figures.human_settings.read_runs`' rows) that learn from the human and have a
    share (:func:`run_share`), with their bootstrap intervals over seeds (:data:`COLUMNS`)."""
    frames = []
    for r in runs[runs.uses_human.astype(bool)].itertuples():
        f = run_share(Path(r.dir))
        if f is not None:
            frames.append(f.assign(task=r.task, steps=r.steps, algo=r.algo, human=r.human, seed=r.seed,
                                   order=[r.order] * len(f), window=range(len(f))))
    if not frames:
        return pd.DataFrame(columns=[*COLUMNS, "order"])
    every = pd.concat(frames, ignore_index=True)
    rows = []
    for key, g in every.groupby([*KEYS, "window"], sort=False):
        row = {**dict(zip([*KEYS, "window"], key, strict=True)), "step_end": int(g.step_end.max()), "runs": len(g),
               "order": g.order.iloc[0]}
        for metric in ("human_share", "human_violation"):
            row[f"{metric}_mean"], row[f"{metric}_low"], row[f"{metric}_high"] = c.bootstrap_ci(g[metric])
        rows.append(row)
    return pd.DataFrame(rows, columns=[*COLUMNS, "order"])


def first_and_last(points: pd.DataFrame, labels: dict[str, str]) -> pd.DataFrame:
    """Per task, budget, human setting (in axis order) and method: the human share of the first and last
    windows, and the last window's ε̂."""
    rows = []
    methods = {a: i for i, a in enumerate(labels)}
    ordered = points.assign(rank=points.human.map({h: i for i, h in enumerate(setting_order(points))}),
                            method_rank=points.algo.map(lambda a: methods.get(a, len(methods))))
    for (task, steps, _, _, algo), g in ordered.groupby(["task", "steps", "rank", "method_rank", "algo"]):
        human = g.human.iloc[0]
        first, last = g.loc[g.window.idxmin()], g.loc[g.window.idxmax()]
        cell = {w: c.fmt_ci(*(r[f"human_share_{s}"] for s in ("mean", "low", "high"))) for w, r in
                (("first", first), ("last", last))}
        rows.append({"task": task, "steps": steps, "human": human, "method": labels.get(algo, algo),
                     "runs": int(last.runs), "first tenth: human share": cell["first"],
                     "last tenth: human share": cell["last"],
                     "last tenth: ε̂": c.fmt_ci(*(last[f"human_violation_{s}"] for s in ("mean", "low", "high")))})
    return pd.DataFrame(rows)


def plot(points: pd.DataFrame, out: Path, title: str, labels: dict[str, str], columns: int = 5) -> list[Path]:
    """The figure of the module's docstring: per task, its human settings in rows of ``columns`` panels."""
    panels = [(task, steps, g, human) for (task, steps), g in points.groupby(["task", "steps"], sort=False)
              for human in setting_order(g)] if len(points) else []
    per_task = [[p for p in panels if p[:2] == key] for key in dict.fromkeys(p[:2] for p in panels)]
    rows = [task[i:i + columns] for task in per_task for i in range(0, len(task), columns)]
    width = min(max([len(panels)] + [1]), columns)
    fig = c.new_figure((2.4 * width + 0.8, 2.2 * max(len(rows), 1) + 1.4))
    grid = fig.subplots(max(len(rows), 1), width, squeeze=False, sharey=True)
    for ax in grid.flat:
        ax.set_axis_off()
    if not rows:
        grid[0, 0].text(0.5, 0.5, "no run has a human_share.csv or a steps.csv", ha="center", va="center")
    colours = {m: f"C{i}" for i, m in enumerate(dict.fromkeys([*labels, *points.algo]))}  # a method keeps its colour
    for i, row in enumerate(rows):
        for k, (task, steps, g, human) in enumerate(row):
            ax = grid[i, k]
            ax.set_axis_on()
            for algo, m in g[g.human == human].groupby("algo", sort=False):
                m = m.sort_values("window")
                ax.plot(m.step_end, m.human_share_mean, color=colours[algo], lw=1.2, label=labels.get(algo, algo))
                ax.fill_between(m.step_end, m.human_share_low, m.human_share_high, color=colours[algo], alpha=0.18,
                                lw=0)
            ax.set_title(f"{task}, {steps} steps: {human}", fontsize=7)
            ax.set_ylim(0, 1.02)
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.3)
            if k == 0:
                ax.set_ylabel("human share (window)", fontsize=8)
            ax.set_xlabel("training step", fontsize=7)
    handles = {lab: hd for ax in grid.flat for hd, lab in zip(*ax.get_legend_handles_labels(), strict=True)}
    if handles:
        fig.legend(handles.values(), handles.keys(), loc="outside lower center", fontsize=8, ncol=len(handles))
    c.title(fig, title, "the fraction of each tenth of training in human control, per human setting",
            f"shaded: {c.BAND}", fontsize=9)
    return c.save_figure(fig, out / "human_sweep_share.png")


def report(runs: pd.DataFrame, out: Path, title: str, labels: dict[str, str]) -> tuple[list[Path], str]:
    """Write ``human_sweep_share.{png,pdf,csv}`` for ``runs``; return them and the markdown section."""
    points = share_points(runs)
    files = plot(points, out, title, labels)
    files.append(write_text(out / "human_sweep_share.csv", points[COLUMNS].to_csv(index=False)))
    table = first_and_last(points, labels)
    users = runs[runs.uses_human.astype(bool)]
    have = int(points.runs[points.window == 0].sum())  # each run with a share has a first window
    text = (f"{have} of the {len(users)} runs that learn from the human have a `{FILE}` or a `steps.csv` (the "
            f"others' `steps.csv` was never on the collecting machine). Mean [{c.INTERVAL}] over those runs; "
            "ε̂: the fraction of the window's human-control steps whose human action violates the intent. The "
            "curves: `human_sweep_share.png`.\n\n" + (c.markdown_table(table) if len(table) else "no runs") + "\n")
    return files, text
