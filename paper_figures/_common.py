"""What every artefact shares: budget tiers, runs through the sweep engine, statistics, tables, figures.

Tiers: ``quick`` (CI: every artefact in minutes, tiny budgets, MiniGrid with 2 gradient steps per
environment step instead of appendix F's 32), ``standard`` (the default: the committed results in
``paper_figures/results/``, small but real budgets on 2 CPU cores) and ``full`` (the paper's budgets:
hours to days). Every run goes through :func:`pvp_hitl.sweeps.driver.run` into one sweep directory per
tier, ``RUNS_DIR/<tier>`` (resumable; a run shared by two artefacts, e.g. PVP on highway, runs once), with
:data:`RUNS_DIR` relative to the working directory, never inside the installed package.

Figures say what they show in words (never a tex label), and what their shaded bands are (:data:`BAND`).

Statistics over seeds (bootstrap intervals, IQM, comparisons, cell text) are :mod:`analysis.seeds`'s, and
Markdown tables :func:`analysis.tables.markdown`; both are re-exported here under the names the artefacts use.
"""

from __future__ import annotations

import json
import os
import subprocess
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from analysis.metrics import training_metrics
from analysis.runs import load_run, test_rows
from analysis.seeds import INTERVAL, bootstrap_ci, compare, finite, fmt_ci, iqm
from analysis.tables import markdown as markdown_table
from runlog.atomic import write_text

#: the default of ``--runs-dir``: relative to the working directory (from the repository's root, where
#: ``.gitignore`` keeps it out of git); never inside the installed package
RUNS_DIR = Path("paper_figures") / "runs"
RESULTS_DIR = Path(__file__).resolve().parent / "results"
TIERS = ("quick", "standard", "full")
MINIGRID = ("minigrid-empty", "minigrid-tworoom", "minigrid-fourroom")
#: algos whose paper defaults wait ``learning_starts`` = 10K random steps (TD3 column of appendix F)
RANDOM_WARMUP = ("td3", "sac-lag")
#: without ``--workers`` the quick tier (CI) runs two runs at a time, the others one (the machine of the
#: committed results is shared)
QUICK_WORKERS = min(2, os.cpu_count() or 1)
#: runs at once in every tier (``python -m paper_figures --workers N``; :func:`set_workers`); None: the
#: tier's default (:func:`workers`)
WORKERS: int | None = None
#: what the shaded band around a curve or the error bar on a bar is, said on every figure that has one
BAND = "95 % bootstrap interval of the mean over seeds"

FIVE = (0, 1, 2, 3, 4)  # the cheap tasks (MiniGrid) run 5 seeds outside the quick tier, the others 3
# task -> (steps, seeds, eval every, eval episodes) per tier
BUDGETS: dict[str, dict[str, tuple[int, tuple[int, ...], int, int]]] = {
    "quick": {"minigrid-empty": (100, (0,), 50, 2), "minigrid-tworoom": (100, (0,), 50, 2),
              "minigrid-fourroom": (100, (0,), 50, 2), "highway": (150, (0,), 0, 1),
              "metadrive": (60, (0,), 0, 1)},
    "standard": {"minigrid-empty": (500, FIVE, 125, 10),
                 "minigrid-tworoom": (1000, FIVE, 250, 10),
                 "minigrid-fourroom": (1000, FIVE, 250, 10), "highway": (1000, (0, 1, 2), 500, 5),
                 "metadrive": (1000, (0,), 0, 2)},
    "full": {"minigrid-empty": (10_000, FIVE, 1000, 50),
             "minigrid-tworoom": (10_000, FIVE, 1000, 50),
             "minigrid-fourroom": (10_000, FIVE, 1000, 50),
             "highway": (30_000, (0, 1, 2), 5000, 50), "metadrive": (40_000, (0, 1, 2), 5000, 50)},
}


def tier(quick: bool = False, full: bool = False) -> str:
    """The tier of the ``--quick`` / ``--full`` flags (neither: ``standard``)."""
    if quick and full:
        raise ValueError("--quick and --full exclude each other")
    return "quick" if quick else "full" if full else "standard"


def budget_text(task: str, level: str) -> str:
    """``"2000 steps x 3 seeds"``: the budget of ``task`` in a tier, for tables and captions."""
    steps, seeds, _, _ = BUDGETS[level][task]
    return f"{steps} steps x {len(seeds)} seed{'s' if len(seeds) > 1 else ''}"


def _base(task: str, level: str, algo: str) -> dict[str, Any]:
    steps, _, every, episodes = BUDGETS[level][task]
    learner: dict[str, Any] = {}
    if level == "quick" and task in MINIGRID:
        learner["gradient_steps"] = 2
    if level != "full" and algo in RANDOM_WARMUP:
        learner["learning_starts"] = min(max(steps // 5, 100), steps)  # else they never update below 10K steps
    return {"task": task, "steps": steps, "learner": learner, "eval": {"every": every, "episodes": episodes},
            "run": {"checkpoint_every": max(steps // 2, 100)}}


def set_workers(n: int) -> None:
    """Run ``n`` runs at once, in every tier (each run is seeded and single-threaded: the results do not
    depend on ``n``)."""
    global WORKERS
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"workers must be a positive integer, got {n!r}")
    WORKERS = n


def workers(level: str) -> int:
    """Runs at once in tier ``level``: ``--workers`` if given, else :data:`QUICK_WORKERS` (quick) or 1."""
    return WORKERS if WORKERS is not None else QUICK_WORKERS if level == "quick" else 1


def grid_specs(task: str, algos: Sequence[str], level: str, axes: dict[str, list[Any]] | None = None,
               base: dict[str, Any] | None = None, seeds: Sequence[int] | None = None,
               batch: int = 1) -> list[dict[str, Any]]:
    """The sweep specs of :func:`run_grid`: ``algos`` x the tier's seeds (or ``seeds``) x ``axes`` on ``task``,
    one spec per group of algos with the same tier overrides; ``batch`` > 1 trains up to that many compatible
    runs together in one process (the sweep engine's ``batch``)."""
    seeds = list(BUDGETS[level][task][1] if seeds is None else seeds)
    groups: dict[str, list[str]] = {}
    for algo in algos:  # algos with the same overrides share one sweep call
        groups.setdefault(json.dumps(_base(task, level, algo), sort_keys=True), []).append(algo)
    specs = []
    for key, members in groups.items():
        spec_base = json.loads(key)
        for k, v in (base or {}).items():
            spec_base[k] = {**spec_base.get(k, {}), **v} if isinstance(v, dict) else v
        specs.append({"base": spec_base, "axes": {"algo": members, "seed": seeds, **(axes or {})},
                      **({"batch": batch} if batch != 1 else {})})
    return specs


def run_grid(task: str, algos: Sequence[str], level: str, runs_dir: Path | None = None,
             axes: dict[str, list[Any]] | None = None, base: dict[str, Any] | None = None,
             seeds: Sequence[int] | None = None, batch: int = 1) -> pd.DataFrame:
    """Run (or resume) ``algos`` x the tier's seeds x ``axes`` on ``task``; one row per run.

    Columns: ``algo``, ``seed``, the axis keys, ``status`` (done/failed), ``dir`` (the run directory),
    ``error`` (last line of the traceback of a failed run). Runs go through the sweep engine into
    ``runs_dir/<level>`` (default :data:`RUNS_DIR`), :func:`workers` at a time, ``batch`` runs per process
    where the algorithm allows (:func:`grid_specs`).
    """
    from pvp_hitl.sweeps.driver import run as run_sweep

    out = (runs_dir or RUNS_DIR) / level
    frames = []
    for spec in grid_specs(task, algos, level, axes, base, seeds, batch):
        frame = run_sweep(spec, out, workers=workers(level), progress=True)
        frame["dir"] = [str(out / "runs" / i) for i in frame["id"]]
        frames.append(frame)
    frame = pd.concat(frames, ignore_index=True)
    frame["error"] = [str(e).strip().splitlines()[-1] if isinstance(e, str) and e.strip() else ""
                      for e in frame["error"]]
    return frame


def done_dirs(frame: pd.DataFrame) -> list[Path]:
    """The directories of the finished runs of a :func:`run_grid` frame."""
    return [Path(d) for d, s in zip(frame["dir"], frame["status"], strict=True) if s == "done"]


# -- per-run numbers ------------------------------------------------------------------------------


def per_run_metrics(dirs: Iterable[Path]) -> pd.DataFrame:
    """Table-1 metrics per run (:func:`analysis.metrics.training_metrics`), plus ``best_success`` (the
    test success of the evaluation chosen on validation) and ``profile``."""
    rows = []
    for d in dirs:
        m = training_metrics(d)
        summary = json.loads((Path(d) / "summary.json").read_text())
        best = summary.get("best_eval") or {}
        cfg = load_run(d).config
        rows.append({**m, "best_success": best.get("success_rate", float("nan")),
                     "profile": cfg.get("human", {}).get("profile", ""), "dir": str(d)})
    return pd.DataFrame(rows)


def curves(dirs: Iterable[Path], metric: str = "success_rate") -> pd.DataFrame:
    """Test-split ``metric`` (and the proxy Qs) against training step, one row per run and evaluation;
    columns ``algo, seed, task, step, value, q_behavior, q_novice, human_rate`` (the takeover rate of the
    training steps up to that evaluation)."""
    rows = []
    for d in dirs:
        run = load_run(d)
        if run.eval is None:
            continue
        intervene = run.steps["intervene"].to_numpy()
        for _, r in test_rows(run.eval).iterrows():
            step = int(r["step"])
            rows.append({"algo": run.config["algo"], "seed": run.config["seed"], "task": run.config["task"],
                         "step": step, "value": float(r[metric]),
                         "q_behavior": float(r.get("q_behavior", np.nan)), "q_novice": float(r.get("q_novice", np.nan)),
                         "human_rate": float(intervene[:step].mean()) if step else 0.0})
    return pd.DataFrame(rows)


# -- outputs --------------------------------------------------------------------------------------


def new_figure(figsize: tuple[float, float] = (6.0, 4.0)) -> Figure:
    """A figure on the Agg canvas (nothing shown, no pyplot state)."""
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def title(fig: Figure, *lines: str, fontsize: float = 10) -> None:
    """``fig``'s title: ``lines``, each wrapped to the figure's width (a narrow figure keeps its words)."""
    import textwrap

    width = max(40, int(fig.get_figwidth() * 72 / (0.55 * fontsize)))  # characters of ~0.55 em on one line
    fig.suptitle("\n".join(textwrap.fill(line, width) for line in lines), fontsize=fontsize)


def band_legend(ax: Any, what: str = BAND, **kwargs: Any) -> None:
    """``ax``'s legend with one more entry: a grey patch that says what the shaded bands are."""
    from matplotlib.patches import Patch

    handles, labels = ax.get_legend_handles_labels()
    ax.legend([*handles, Patch(facecolor="gray", alpha=0.25, lw=0)], [*labels, f"shaded: {what}"], **kwargs)


def bar_panel(ax: Any, bars: Sequence[tuple[float, Iterable[float], str, str | None]], *, rate: bool,
              width: float = 0.8) -> None:
    """Bars ``(x, values over seeds, colour, legend label or None)``: the mean with its bootstrap interval as
    an error bar, each seed a dot, the mean written above the bar (a bar of 0 is seen as one) and "no run"
    where there are no values. The y axis starts at 0 and ends above the largest value: 1.12 for a rate, at
    least 1 for a count (so an all-zero count axis is 0 to 1, not matplotlib's -0.04 to 0.04)."""
    top = 0.0
    for x, values, color, label in bars:
        y = finite(values)
        m, lo, hi = bootstrap_ci(y)
        if not np.isfinite(m):
            ax.text(x, 0.02, "no run", transform=ax.get_xaxis_transform(), ha="center", va="bottom",
                    rotation=90, fontsize=7, color="gray")
            continue
        ax.bar(x, m, width, color=color, label=label)
        ax.errorbar(x, m, yerr=[[m - lo], [hi - m]], color="k", capsize=3)
        ax.scatter(np.full(len(y), x), y, s=8, color="k", zorder=3)
        ax.annotate(f"{m:.2f}" if rate else f"{m:.3g}", (x, max(hi, float(y.max()))), xytext=(0, 2),
                    textcoords="offset points", ha="center", va="bottom", fontsize=6)
        top = max(top, hi, float(y.max()))
    ax.set_ylim(0, 1.12 if rate else max(1.0, 1.15 * top))


def save_figure(fig: Figure, path: Path) -> list[Path]:
    """Save ``fig`` as ``path`` (``.png``) and the PDF beside it; returns both paths."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    fig.savefig(path.with_suffix(".pdf"))
    return [path, path.with_suffix(".pdf")]


def write_outputs(out: Path, name: str, frame: pd.DataFrame, title: str, notes: Sequence[str]) -> list[Path]:
    """Write ``name.csv`` and ``name.md`` (a title, the table, then ``notes`` as a list) into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    csv, md = out / f"{name}.csv", out / f"{name}.md"
    write_text(csv, frame.to_csv(index=False))
    write_text(md, f"# {title}\n\n{markdown_table(frame)}\n\n" + "".join(f"- {n}\n" for n in notes))
    return [csv, md]


def shown_path(d: str | Path) -> str:
    """A path as the committed files show it: relative to the repository when inside it (no machine's layout)."""
    try:
        return str(Path(d).resolve().relative_to(RESULTS_DIR.parents[1]))
    except ValueError:
        return str(d)


def commit() -> str:
    """The repository's HEAD commit (short), ``+dirty`` when the work tree differs; ``unknown`` outside git."""
    root = Path(__file__).resolve().parents[1]
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True,
                              check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "pvp_hitl", "paper_figures", "analysis"],
                               cwd=root, capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    lines = [ln for ln in dirty.splitlines() if "paper_figures/results" not in ln and "paper_figures/runs" not in ln]
    return head + ("+dirty" if lines else "")


__all__ = ["BAND", "BUDGETS", "INTERVAL", "MINIGRID", "RESULTS_DIR", "RUNS_DIR", "TIERS", "band_legend", "bar_panel",
           "bootstrap_ci", "budget_text", "commit", "compare", "curves", "done_dirs", "finite", "fmt_ci", "grid_specs",
           "iqm", "markdown_table", "new_figure", "per_run_metrics", "run_grid", "save_figure", "set_workers", "tier",
           "title", "workers", "write_outputs"]
