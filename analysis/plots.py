"""Plots of the bound, learning curves and intervention rate, saved as PNG.

Figures are built on :class:`matplotlib.figure.Figure` with the Agg canvas, never through pyplot, so
nothing is ever shown and no global backend is switched. Every function returns the path it wrote.
"""

from __future__ import annotations

import os
import textwrap
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from analysis.bound import BoundReport, check
from analysis.runs import Run, as_run, test_rows
from analysis.tables import reports_frame

PathLike = str | os.PathLike[str]


def _new_figure(figsize: tuple[float, float] = (6.0, 4.0)) -> Figure:
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


RATES = ("success_rate", "route_completion", "intervention_rate", "takeover_rate")


def _save(fig: Figure, path: PathLike) -> Path:
    """Save ``fig`` as the PNG ``path`` and as a PDF beside it (same name, ``.pdf``)."""
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise ValueError(f"plots are saved as PNG (and a PDF beside it); got the path {path}")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format="png", dpi=120)
    fig.savefig(path.with_suffix(".pdf"), format="pdf")
    return path


def _band(ax: Any, grid: np.ndarray, mean: np.ndarray, std: np.ndarray, color: Any, rate: bool) -> None:
    """mean ± std, clipped to [0, 1] for a rate (a success rate has no values outside it); the legend's title
    says so (:func:`_legend_title`)."""
    low, high = mean - std, mean + std
    if rate:
        low, high = np.clip(low, 0.0, 1.0), np.clip(high, 0.0, 1.0)
    ax.fill_between(grid, low, high, color=color, alpha=0.2, lw=0)


def _legend_title(group_by: str | None, groups: dict[str, list[Any]]) -> str | None:
    """The legend's title: what the lines are grouped by and, where a group has several runs, what its
    shaded band is."""
    band = "line: mean over runs; shaded: ± std (ddof 1)" if any(len(g) > 1 for g in groups.values()) else None
    return "; ".join(t for t in (group_by, band) if t) or None


def _as_reports_frame(data: pd.DataFrame | Sequence[PathLike | Run | BoundReport], **check_kwargs: Any
                      ) -> pd.DataFrame:
    if isinstance(data, pd.DataFrame):
        return data
    reports = [d if isinstance(d, BoundReport) else check(d, **check_kwargs) for d in data]
    if not reports:
        raise ValueError("no runs or reports to plot")
    return reports_frame(reports)


def plot_bound_sweep(data: pd.DataFrame | Sequence[PathLike | Run | BoundReport], x: str, path: PathLike,
                     *, logy: bool = False, context: str | None = None, **check_kwargs: Any) -> Path:
    """S (discounted, with its interval) against the bounds over a sweep of ``x``.

    Args:
        data: run directories / Runs / BoundReports (checked with ``check_kwargs``), or a DataFrame as
            returned by :func:`analysis.tables.reports_frame`.
        x: the swept column: ``"epsilon"``, ``"kappa"``, ``"delay"`` or any column of the frame
            (``human_<key>`` columns hold the rest of the config's ``[human]`` table).
        path: the PNG to write (and the PDF beside it).
        context: a line under the title saying what was swept on what (task, novice, seeds, the other
            parameters).

    Each run is a point with its interval; lines join the means over the runs at each ``x``: the
    params bound (kappa, epsilon of the human), the effective-miss bound, and the measured bounds
    under the discounted and the uniform weighting, each in its own colour, dash and marker, and the
    later ones drawn thinner over the earlier, so that a bound equal to another still shows.
    """
    df = _as_reports_frame(data, **check_kwargs)
    if x not in df.columns and f"human_{x}" in df.columns:
        x = f"human_{x}"
    if x not in df.columns:
        raise ValueError(f"plot_bound_sweep: no column {x!r} in the reports (have {', '.join(df.columns)})")
    df = df.dropna(subset=[x]).sort_values(x)
    if df.empty:
        raise ValueError(f"plot_bound_sweep: column {x!r} holds no values")
    fig = _new_figure()
    ax = fig.add_subplot()
    xs = df[x].to_numpy(dtype=float)
    s = df["discounted_S"].to_numpy(dtype=float)
    err = np.vstack([s - df["discounted_S_low"].to_numpy(dtype=float),
                     df["discounted_S_high"].to_numpy(dtype=float) - s])
    ax.errorbar(xs, s, yerr=np.nan_to_num(np.abs(err)), fmt="o", color="black", ms=4, capsize=2,
                label="S (discounted) per run, with its interval", zorder=3)
    means = df.groupby(x, sort=True).mean(numeric_only=True)
    lines = [  # (column, label, colour, dash, marker, width): widest first, so that equal lines both show
        ("discounted_bound_params", "(κ + εψ)/(1−γ), the human's parameters", "tab:red", "-", "s", 3.5),
        ("discounted_bound_eff", "(κ_eff + εψ)/(1−γ), effective miss rate", "tab:orange", "-.", "^", 2.5),
        ("discounted_bound_measured", "(κ̂ + ε̂ψ)/(1−γ), measured, discounted", "tab:blue", "--", "D", 1.8),
        ("uniform_bound_measured", "(κ̂ + ε̂ψ)/(1−γ), measured, uniform weights", "tab:green", ":", "x", 1.4),
    ]
    for col, label, color, style, marker, width in lines:
        if col in means.columns and means[col].notna().any():
            ax.plot(means.index.to_numpy(dtype=float), means[col].to_numpy(dtype=float), style, color=color,
                    marker=marker, ms=5, mfc="none", lw=width, alpha=0.9, label=label)
    ax.plot(means.index.to_numpy(dtype=float), means["discounted_S"].to_numpy(dtype=float), "-",
            color="black", lw=0.8, label="S, mean over runs")
    ax.set_xlabel(x.removeprefix("human_"))
    ax.set_ylabel("discounted intent violation")
    if logy:
        ax.set_yscale("symlog", linthresh=1e-2)
    ax.legend(fontsize="x-small")
    ax.set_title("Intent-violation bound (PVP, appendix D): S against its bounds"
                 + "".join(f"\n{textwrap.fill(line, 90)}" for line in (context or "").splitlines()), fontsize=9)
    return _save(fig, path)


def _group_value(run: Run, key: str | None) -> str:
    if key is None:
        return run.name
    value = run.config.get(key, run.config.get("human", {}).get(key))
    return str(value) if value is not None else "?"


def _mean_std_on_grid(curves: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, ...]:
    """Interpolate each (x, y) curve onto the union of the x's (NaN outside its range); mean and std."""
    grid = np.unique(np.concatenate([c[0] for c in curves]))
    ys = np.full((len(curves), grid.size), np.nan)
    for k, (cx, cy) in enumerate(curves):
        order = np.argsort(cx)
        cx, cy = cx[order], cy[order]
        inside = (grid >= cx[0]) & (grid <= cx[-1])
        ys[k, inside] = np.interp(grid[inside], cx, cy)
    finite = np.isfinite(ys)
    count = finite.sum(axis=0)
    mean = np.where(count > 0, np.where(finite, ys, 0.0).sum(axis=0) / np.maximum(count, 1), np.nan)
    dev = np.where(finite, ys - mean, 0.0)
    std = np.where(count > 1, np.sqrt((dev**2).sum(axis=0) / np.maximum(count - 1, 1)), 0.0)
    return grid, mean, std


def plot_learning_curves(runs: Sequence[PathLike | Run], path: PathLike, *, metric: str = "success_rate",
                         group_by: str | None = "algo") -> Path:
    """Evaluation ``metric`` against training step, mean ± std over the runs (seeds) of each group.

    ``group_by`` is a top-level config key (``algo``, ``task``) or a ``[human]`` key; None plots
    every run on its own. Runs evaluated at different steps are interpolated onto the union of steps.
    """
    loaded = [as_run(r) for r in runs]
    groups: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    for run in loaded:
        if run.eval is None or run.eval.empty:
            raise ValueError(f"{run.path}: no eval.csv to plot learning curves from")
        if metric not in run.eval.columns:
            raise ValueError(f"{run.path}: eval.csv has no column {metric!r}")
        ev = test_rows(run.eval).dropna(subset=[metric])  # the test split (validation selects, test reports)
        if ev.empty:
            continue
        groups.setdefault(_group_value(run, group_by), []).append(
            (ev["step"].to_numpy(dtype=float), ev[metric].to_numpy(dtype=float)))
    if not groups:
        raise ValueError(f"plot_learning_curves: no finite values of {metric!r}")
    fig = _new_figure()
    ax = fig.add_subplot()
    for name, curves in sorted(groups.items()):
        grid, mean, std = _mean_std_on_grid(curves)
        line = ax.plot(grid, mean, label=f"{name} (n={len(curves)})")[0]
        _band(ax, grid, mean, std, line.get_color(), metric in RATES)
    ax.set_xlabel("training step")
    ax.set_ylabel(metric.replace("_", " "))
    if metric in RATES:
        ax.set_ylim(0.0, 1.02)
    ax.legend(fontsize="small", title=_legend_title(group_by, groups))
    return _save(fig, path)


def plot_intervention_rate(runs: Sequence[PathLike | Run], path: PathLike, *, window: int = 500,
                           group_by: str | None = None) -> Path:
    """Rolling mean of ``intervene`` (window of ``window`` steps) against the global step.

    With ``group_by`` (a config key) the runs of a group are averaged, mean ± std over them.
    """
    if window < 1:
        raise ValueError(f"window must be >= 1, got {window}")
    groups: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    for run in (as_run(r) for r in runs):
        steps = run.steps
        rate = steps["intervene"].astype(float).rolling(window, min_periods=1).mean()
        groups.setdefault(_group_value(run, group_by), []).append(
            (steps["step"].to_numpy(dtype=float), rate.to_numpy()))
    if not groups:
        raise ValueError("plot_intervention_rate: no runs given")
    fig = _new_figure()
    ax = fig.add_subplot()
    for name, curves in sorted(groups.items()):
        grid, mean, std = _mean_std_on_grid(curves)
        line = ax.plot(grid, mean, label=f"{name}" + (f" (n={len(curves)})" if len(curves) > 1 else ""))[0]
        if len(curves) > 1:
            _band(ax, grid, mean, std, line.get_color(), rate=True)
    ax.set_xlabel("training step")
    ax.set_ylabel(f"intervention rate (rolling mean, {window} steps)")
    ax.set_ylim(0.0, 1.02)
    ax.legend(fontsize="small", title=_legend_title(group_by, groups))
    return _save(fig, path)
