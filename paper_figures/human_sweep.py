"""The imperfect-human study (issue #31): how PVP and its baselines depend on the human.

Reads every finished run of the study (the standard and full tiers: the runs committed under
``paper_figures/results/human_sweep/``; they train nothing: the lead runs the study from the sweep specs
of ``paper_figures/studies/human_study.py``), groups them by task x budget x method x human setting
(:mod:`paper_figures.human_settings`) and writes:

* ``human_sweep.{png,pdf}``: per task, heatmaps method x human of the test success of the evaluation
  selected on validation and of the human data (fraction of training steps in human control), each cell
  the mean and its 95 % percentile-bootstrap interval over seeds; a cell the study's specs plan but no run
  has reached is "no runs";
* ``human_sweep.{csv,md}``: the cells (final test success as well), the verdicts, the bound and the
  CPU-hours; ``human_sweep_verdicts.{csv,md}``: per human setting, PVP "better" / "tied" / "worse" than the
  best baseline (disjoint 95 % intervals; "n/a" with fewer than 2 seeds on a side);
  ``human_sweep_bound.csv``: for PVP runs, the verdict of the bound of appendix D per human setting and
  the human as the logs measured it (:mod:`paper_figures.human_bound`); ``human_sweep_runs.csv``: one row
  per run;
* ``human_sweep_axes.{png,pdf,csv}``: the same cells laid along each axis of the human model, the perfect human
  at 0 (:mod:`paper_figures.human_axes`);
* ``human_sweep_share.{png,pdf,csv}``: the human data over training, per method and human setting
  (:mod:`paper_figures.human_share`);
* ``human_sweep_tuned.csv``, ``human_sweep_tuned_verdicts.csv``: each method's key hyper-parameter chosen per
  human setting on validation, from the study's runs and those of :data:`TUNING_DIRS`, and the verdicts at the
  chosen values (:mod:`paper_figures.human_tuned`).

``--quick`` (CI) trains a tiny study itself through the sweep engine: MiniGrid two-room at the quick
budget, PVP and HG-DAgger x {perfect, κ 0.5} x 2 seeds, PVP's runs batched.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib import colormaps
from matplotlib.patches import Rectangle

from analysis.seeds import finite
from paper_figures import _common as c
from paper_figures import human_axes, human_share, human_tuned
from paper_figures.human_bound import bound_table, bound_verdict
from paper_figures.human_settings import (
    KEYS,
    NO_HUMAN,
    cpu_hours,
    planned_dirs,
    read_runs,
    run_dirs,
    setting_order,
    study_design,
)
from paper_figures.human_verdicts import DEMONSTRATIONS_ONLY, LABELS, PVP, best_baseline, is_baseline, verdict
from runlog.atomic import write_text

COMMITTED = c.RESULTS_DIR / "human_sweep"
#: committed runs of the study's cells at other values of a tuned hyper-parameter (paper_figures.human_tuned)
TUNING_DIRS = tuple(c.RESULTS_DIR / "checks" / name for name in ("minigrid-imitation-passes-noise",
                                                                  "minigrid-tuned-per-human"))
INTERVAL = c.INTERVAL
#: the quick tier's study: c.run_grid's arguments
QUICK = {"task": "minigrid-tworoom", "algos": ("pvp", "hg-dagger"), "axes": {"human.kappa": [0.0, 0.5]},
         "seeds": (0, 1), "batch": 4}
METRICS = {"success": "test success (evaluation selected on validation)", "final": "final test success",
           "human_data": "human data (fraction of training steps in human control)"}


def _method_order(algos: Sequence[str]) -> list[str]:
    first = [a for a in LABELS if a in algos]
    return first + sorted(set(algos) - set(first))


def cells(runs: pd.DataFrame, design: pd.DataFrame) -> pd.DataFrame:
    """The grid of each task and budget: every method x every human setting of its runs or its design, with
    ``runs``, ``planned`` (the specs' count), ``seeds``, each metric's mean / low / high over seeds,
    ``cpu_hours`` and ``status``: "runs", "no runs" (planned, none finished) or "not in study"."""
    both = pd.concat([runs[[*KEYS, "order", "uses_human"]], design[[*KEYS, "order", "uses_human"]]])
    planned = design.groupby(KEYS).size().to_dict()
    groups = dict(list(runs.groupby(KEYS)))
    rows = []
    for (task, steps), b in both.groupby(["task", "steps"], sort=False):
        orders, uses = dict(zip(b.human, b.order, strict=True)), dict(zip(b.algo, b.uses_human, strict=True))
        for algo in _method_order(list(uses)):
            for human in setting_order(b):
                key = (task, steps, algo, human)
                g = groups.get(key, runs.iloc[:0])
                row: dict[str, Any] = {**dict(zip(KEYS, key, strict=True)), "order": orders[human],
                                       "uses_human": bool(uses[algo]), "runs": len(g), "planned": planned.get(key, 0),
                                       "seeds": " ".join(str(s) for s in sorted(g["seed"]))}
                for metric in METRICS:
                    row[f"{metric}_mean"], row[f"{metric}_low"], row[f"{metric}_high"] = c.bootstrap_ci(g[metric])
                row["cpu_hours"] = float(g["cpu_hours"].sum())
                row["status"] = "runs" if len(g) else "no runs" if row["planned"] else "not in study"
                rows.append(row)
    columns = [*KEYS, "order", "uses_human", "runs", "planned", "seeds",
               *(f"{m}_{s}" for m in METRICS for s in ("mean", "low", "high")), "cpu_hours", "status"]
    return pd.DataFrame(rows, columns=columns)


def _best(bases: dict[str, pd.DataFrame]) -> str | None:
    return best_baseline({a: b.success for a, b in bases.items()})


def verdicts(table: pd.DataFrame, runs: pd.DataFrame) -> pd.DataFrame:
    """Per task, budget and human setting: PVP against the baseline with the highest mean success among those
    with 2 seeds or more (any baseline when none has 2); the baselines left out for their one seed are listed.
    Beside it, PVP against the best interactive baseline (one that, like PVP, learns from the human's takeovers:
    not :data:`DEMONSTRATIONS_ONLY`, whose data is all the human's): the same rule, a fairer match of human data."""
    rows = []
    for (task, steps), tc in table[table.uses_human.astype(bool)].groupby(["task", "steps"], sort=False):
        for human in [h for h in setting_order(tc) if h != NO_HUMAN]:
            g = runs[(runs.task == task) & (runs.steps == steps) & (runs.human == human)]
            pvp = g[g.algo == PVP]
            mask = np.array([is_baseline(a, u) for a, u in zip(g.algo, g.uses_human, strict=True)], dtype=bool)
            bases = {a: b for a, b in g[mask].groupby("algo") if len(finite(b.success))}
            seeded = [a for a in sorted(bases) if len(finite(bases[a].success)) >= 2]  # a verdict needs 2 seeds
            best = _best(bases)
            interactive = _best({a: b for a, b in bases.items() if a not in DEMONSTRATIONS_ONLY})
            unseeded = ", ".join(f"{LABELS.get(a, a)} {finite(bases[a].success).mean():.2f} "
                                 f"(n={len(finite(bases[a].success))})" for a in sorted(bases)
                                 if a not in seeded and a != best)
            base = bases[best] if best else g.iloc[:0]
            result = verdict(pvp.success, base.success)
            why = ("no PVP runs" if pvp.empty else "no baseline runs" if best is None else
                   f"fewer than 2 seeds (PVP {len(pvp)}, {best} {len(base)})" if result == "n/a" else "")
            rows.append({"task": task, "steps": steps, "human": human,
                         "PVP success": c.fmt_ci(*c.bootstrap_ci(pvp.success)), "PVP seeds": len(pvp),
                         "best baseline": LABELS.get(best, best) if best else "–",
                         "baseline success": c.fmt_ci(*c.bootstrap_ci(base.success)), "baseline seeds": len(base),
                         "PVP vs best baseline": result, "why n/a": why,
                         "baselines with one seed (not compared)": unseeded or "–",
                         "PVP human data": c.fmt_ci(*c.bootstrap_ci(pvp.human_data)),
                         "baseline human data": c.fmt_ci(*c.bootstrap_ci(base.human_data)),
                         "best interactive baseline": LABELS.get(interactive, interactive) if interactive else "–",
                         "PVP vs best interactive baseline": verdict(pvp.success, bases[interactive].success)
                         if interactive else "n/a"})
    return pd.DataFrame(rows)


def _cell_text(r: pd.Series, metric: str) -> str:
    if r["status"] != "runs":
        return str(r["status"])
    if metric == "human_data" and not r["uses_human"]:
        return NO_HUMAN
    m, lo, hi = (r[f"{metric}_{s}"] for s in ("mean", "low", "high"))
    if not np.isfinite(m):
        return "–"
    spread = "" if lo == hi == m else f"\n[{lo:.2f}, {hi:.2f}]"
    return f"{m:.2f}{spread}\nn={r['runs']}"


def plot(table: pd.DataFrame, out: Path, title: str) -> list[Path]:
    """Per task and budget, the heatmaps method x human of success and human data (rows of the figure)."""
    groups = list(table.groupby(["task", "steps"], sort=False)) if len(table) else []
    width = max([len(set(g.human)) for _, g in groups] + [4])
    heights = [max(len(set(g.algo)), 1) + 2 for _, g in groups for _ in (0, 1)] or [3]
    fig = c.new_figure((2.0 + 1.35 * width, 0.55 * sum(heights) + 1.5))
    axes = fig.subplots(len(heights), 1, height_ratios=heights, squeeze=False)[:, 0]
    if not groups:
        axes[0].text(0.5, 0.5, "no runs found", ha="center", va="center")
        axes[0].set_axis_off()
    for i, ((task, steps), g) in enumerate(groups):
        humans, methods = setting_order(g), _method_order(list(g.algo))
        for j, (metric, cmap) in enumerate((("success", "viridis"), ("human_data", "Oranges"))):
            ax, grid = axes[2 * i + j], np.full((len(methods), len(humans)), np.nan)
            for _, r in g.iterrows():
                y, x = methods.index(r["algo"]), humans.index(r["human"])
                grid[y, x] = r[f"{metric}_mean"] if r["status"] == "runs" else np.nan
                if r["status"] == "not in study":
                    ax.add_patch(Rectangle((x - 0.5, y - 0.5), 1, 1, facecolor="white", edgecolor="0.75", hatch="///",
                                           lw=0))
                ax.text(x, y, _cell_text(r, metric), ha="center", va="center", fontsize=7,
                        bbox={"facecolor": "white", "alpha": 0.65, "lw": 0, "pad": 1})
            colours = colormaps[cmap].with_extremes(bad="0.88")
            image = ax.imshow(np.ma.masked_invalid(grid), cmap=colours, vmin=0, vmax=1, aspect="auto")
            ax.set_xticks(range(len(humans)), humans, rotation=20, ha="right", fontsize=8)
            ax.set_yticks(range(len(methods)), [LABELS.get(m, m) for m in methods], fontsize=8)
            ax.set_title(f"{task}, {steps} steps: {METRICS[metric]}", fontsize=9)
            fig.colorbar(image, ax=ax, label="success" if metric == "success" else "human data", shrink=0.9)
    fig.suptitle(f"{title}\ncells: mean [{INTERVAL}], n = seeds\ngrey: no runs yet; hatched: not in the study",
                 fontsize=10)
    return c.save_figure(fig, out / "human_sweep.png")


def _pivot(table: pd.DataFrame, metric: str) -> str:
    parts = []
    for (task, steps), g in table.groupby(["task", "steps"], sort=False):
        humans = setting_order(g)
        methods = _method_order(list(g.algo))
        rows = [{"method": LABELS.get(m, m), **{h: "" for h in humans}} for m in methods]
        for _, r in g.iterrows():
            text = _cell_text(r, metric).replace("\n[", " [").replace("\nn=", " (n=")
            rows[methods.index(r["algo"])][r["human"]] = text + (")" if "(n=" in text else "")
        parts.append(f"**{task}, {steps} steps**\n\n{c.markdown_table(pd.DataFrame(rows))}\n")
    return "\n".join(parts) or "no runs\n"


def report(dirs: Sequence[Path], specs: Sequence[Path | dict[str, Any]], out: Path, title: str,
           notes: Sequence[str] = (), tuning_dirs: Sequence[Path] = ()) -> list[Path]:
    """Write every file of the module's docstring for the runs in ``dirs``, planned by ``specs``; the runs under
    ``tuning_dirs`` join the study's in the choice of hyper-parameters per human."""
    runs, run_notes = read_runs(dirs)
    design, design_notes = study_design(specs)
    runs["cpu_hours"] = cpu_hours(runs, design)
    runs["bound"], runs["bound_source"], runs["kappa_hat"], runs["epsilon_hat"] = "", "", np.nan, np.nan
    for i in runs.index[runs.algo == PVP]:
        verdict, source, human = bound_verdict(Path(runs.loc[i, "dir"]))
        runs.loc[i, ["bound", "bound_source"]] = verdict, source
        runs.loc[i, ["kappa_hat", "epsilon_hat"]] = human.get("kappa_hat", np.nan), human.get("epsilon_hat", np.nan)
    table = cells(runs, design)
    judged, bound = verdicts(table, runs), bound_table(runs, PVP)
    out.mkdir(parents=True, exist_ok=True)
    files = plot(table, out, title) + human_axes.report(table, out, title, LABELS)
    share_files, share_text = human_share.report(runs, out, title, LABELS)
    files += share_files
    tuned_files, tuned_text = human_tuned.report(runs, tuning_dirs, out, LABELS)
    files += tuned_files
    for name, frame in (("human_sweep", table.drop(columns=["order"])), ("human_sweep_verdicts", judged),
                        ("human_sweep_bound", bound), ("human_sweep_runs", runs.drop(columns=["order"]).assign(
                            dir=[c.shown_path(d) for d in runs.dir]))):
        files.append(write_text(out / f"{name}.csv", frame.to_csv(index=False)))
    hours = runs.groupby(["task", "steps"], sort=False).agg(runs=("dir", "size"), wall_hours=("wall_time", "sum"),
                                                            cpu_hours=("cpu_hours", "sum")).reset_index()
    hours["wall_hours"] = (hours["wall_hours"] / 3600).round(2)
    hours["cpu_hours"] = hours["cpu_hours"].round(2)
    rule = ("verdict: PVP better / worse than the best baseline (the one with the highest mean success in that "
            "human setting among those with 2 seeds or more; a baseline with one seed is listed, not compared) when "
            "their 95 % bootstrap intervals over seeds are disjoint, tied when they overlap, "
            "n/a with fewer than 2 seeds on a side; picking the best on the same seeds favours the baseline")
    cpu = ("CPU-hours: per run, summary.json's cpu_time (the training process's CPU seconds, and its child "
           "processes' since session 13: its cpu_scope; highway and MiniGrid runs have none) over its group_size; "
           "for runs older than cpu_time, the wall_time divided by the size of the co-trained group the spec's "
           "batch forms (wall time counts pauses and a loaded machine: an upper bound); wall_hours is the plain "
           "sum of wall times. The runs' machine: each wave's README.txt (since session 17 also summary.json's cpus)")
    body = [f"# {title}\n", f"Cells: mean [{INTERVAL}] (n = seeds). {len(runs)} runs read; "
            f"{int(table.planned.sum())} planned by the specs.\n"]
    for metric in METRICS:
        body += [f"## {METRICS[metric].capitalize()}\n", _pivot(table, metric)]
    body += ["## PVP against the best baseline, per human setting\n", c.markdown_table(judged) + "\n",
             "Along each axis of the human model (the perfect human at 0): `human_sweep_axes.png`, its points "
             "`human_sweep_axes.csv`.\n", "## The human data over training\n", share_text,
             "## Hyper-parameters chosen per human on validation\n", tuned_text,
             "## The bound (appendix D) on PVP's runs\n", c.markdown_table(bound) + "\n",
             f"## Compute: {hours.cpu_hours.sum():.2f} CPU-hours ({hours.wall_hours.sum():.2f} run wall-hours)\n",
             c.markdown_table(hours) + "\n", "## Notes\n"]
    body += [f"- {n}" for n in [rule, cpu, *notes, *run_notes, *design_notes, f"commit {c.commit()}"]]
    files.append(write_text(out / "human_sweep.md", "\n".join(body) + "\n"))
    files.append(write_text(out / "human_sweep_verdicts.md", f"# {title}: PVP against the best baseline\n\n"
                            f"{c.markdown_table(judged)}\n\n- {rule}\n"))
    return files


def make(out: Path, quick: bool = False, full: bool = False, runs_dir: Path | None = None) -> list[Path]:
    """Quick: train the tiny study into ``runs_dir/quick``, then report it. Otherwise report the committed
    study runs, planned by ``paper_figures/studies/human_study.py`` (``runs_dir`` unused: nothing is trained;
    :func:`report` reads any other run directories)."""
    level = c.tier(quick, full)
    if quick:
        frame = c.run_grid(level="quick", runs_dir=runs_dir, **QUICK)
        specs: list[Path | dict[str, Any]] = list(c.grid_specs(level="quick", **QUICK))
        return report(c.done_dirs(frame), specs, out, "Imperfect humans, quick tier (CI, not results)",
                      ["quick tier: 2 gradient steps per environment step instead of appendix F's 32"])
    from paper_figures.studies.human_study import all_specs

    waves = [f"{p.parent.relative_to(COMMITTED)}: {p.read_text().splitlines()[0]}"
             for p in sorted(COMMITTED.rglob("README.txt"))]
    dirs, left_out = planned_dirs(run_dirs(COMMITTED), all_specs())
    return report(dirs, all_specs(), out,
                  f"Imperfect humans: PVP and its baselines across human settings ({level} tier: the committed runs)",
                  [f"runs: {c.shown_path(str(COMMITTED))}; plan: paper_figures/studies/human_study.py", *waves,
                   *left_out], tuning_dirs=[d for d in TUNING_DIRS if d.is_dir()])
