"""The runs of MetaDrive's Table 1 study (issue 30), read from their small files, and their statistics.

A run's protocol comes from its ``config.toml`` through the study plan's
:func:`paper_figures.studies.metadrive_table1.protocol_of` ("authors", "idm-guard", "none" for TD3,
"other"), never from a directory name. :func:`read_study` gives one row per finished run;
:func:`group_table` one row per (protocol, method) of the runs or of the plan; :func:`table1_rows` the
runs in the columns of ``table_methods`` and ``table_devices`` (which show them as their MetaDrive 40K
rows where the committed study has runs).

Intervals (95 %): the three test successes (final, val-selected, best-on-test) by the two-stage bootstrap
of :func:`analysis.seeds.success_ci`, which counts both the seeds and each seed's finite test scenes; every
other column by the percentile bootstrap over seeds of :func:`analysis.seeds.bootstrap_ci`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from analysis.seeds import success_ci
from paper_figures import _common as c
from paper_figures.human_settings import finished_runs, run_dirs
from paper_figures.studies.metadrive_table1 import all_specs, protocol_of

COMMITTED = c.RESULTS_DIR / "metadrive_table1" / "runs"
#: the rows' order: Table 1's methods as the study runs them
METHODS = ("pvp", "pvp-released", "haco", "hg-dagger", "iwr", "bc", "td3")
PROTOCOL_ORDER = ("authors", "idm-guard", "none", "other")
#: the three test successes of a summary: column -> (summary key, what it is)
SUCCESS = {"final": ("final_eval", "final checkpoint"),
           "val_selected": ("best_eval", "checkpoint selected on the validation scenes"),
           "best_on_test": ("best_on_test", "optimistic: selected on the test scenes (the paper's statistic)")}
#: the other columns with a seed-bootstrap interval
OTHER = ("human_steps", "human_rate", "cost_steps", "crash_events", "wall_h", "cpu_h", "eval_bound_s", "eval_s")
RUN_COLUMNS = ["protocol", "algo", "seed", "steps", "episodes", *SUCCESS, "val_step", "test_step", "test_return",
               "test_cost", "human_steps", "human_rate", "cost_steps", "crash_events", "wall_h", "cpu_h",
               "cpu_scope", "group_size", "snapshots", "eval_workers", "eval_bound_s", "eval_s", "precision", "dir"]
def _success(summary: dict[str, Any], key: str) -> float:
    return float((summary.get(key) or {}).get("success_rate", math.nan))


def _run_row(d: Path, cfg: dict[str, Any], s: dict[str, Any]) -> dict[str, Any]:
    ev = cfg.get("eval", {})
    snapshots = int((s.get("files", {}).get("eval.csv", {}).get("rows", 0) or 0) // 2)
    if not snapshots and (d / "eval.csv").exists():
        snapshots = int((pd.read_csv(d / "eval.csv").split == "test").sum())
    wall, cpu = float(s.get("wall_time", math.nan)), s.get("cpu_time")
    timed, eval_wall = s.get("evaluations"), s.get("eval_wall_time")  # recorded by runs since session 11
    final = s.get("final_eval") or {}
    return {"protocol": protocol_of(cfg), "algo": str(cfg.get("algo", "")), "seed": int(cfg.get("seed", 0)),
            "steps": int(cfg.get("steps", 0)), "episodes": int(ev.get("episodes", 0)),
            **{col: _success(s, key) for col, (key, _) in SUCCESS.items()},
            "val_step": (s.get("best_eval") or {}).get("step"), "test_step": (s.get("best_on_test") or {}).get("step"),
            "test_return": float(final.get("episodic_return", math.nan)),
            "test_cost": float(final.get("episodic_cost", math.nan)),
            "human_steps": int(s.get("human_steps", 0)), "human_rate": float(s.get("intervention_rate", math.nan)),
            "cost_steps": float(s.get("total_safety_cost", math.nan)),
            "crash_events": float(s.get("crash_events", math.nan)), "wall_h": wall / 3600,
            "cpu_h": float(cpu) / 3600 if cpu is not None else math.nan,
            "cpu_scope": str(s.get("cpu_scope", "process")), "group_size": int(s.get("group_size", 1)),
            "snapshots": snapshots, "eval_workers": int(ev.get("workers", 0)),
            # a run from before evaluations were timed: with in-process evaluation (workers 0) its wall time bounds one
            "eval_bound_s": wall / snapshots if snapshots and not ev.get("workers") else math.nan,
            "eval_s": float(eval_wall) / timed if timed else math.nan,
            "precision": str(cfg.get("learner", {}).get("precision", "fp32")), "dir": str(d)}


def read_study(dirs: Iterable[Path]) -> tuple[pd.DataFrame, list[str]]:
    """One row per finished run of ``dirs`` (columns :data:`RUN_COLUMNS`), and notes on what was left out
    (unreadable, unfinished or stopped, the same run twice)."""
    notes: list[str] = []
    rows = [_run_row(d, cfg, s) for d, cfg, s, _ in finished_runs(dirs, notes, name=lambda d: d.name, stopped=True)]
    frame = pd.DataFrame(rows, columns=RUN_COLUMNS)
    return frame.sort_values(["protocol", "algo", "seed"], key=_order_key, ignore_index=True), notes


def _order_key(col: pd.Series) -> pd.Series:
    """Protocols and methods in the table's order (unknown ones after, by name); other columns as they are."""
    order = {"protocol": PROTOCOL_ORDER, "algo": METHODS}.get(str(col.name))
    return col.map(lambda v: f"{order.index(v) if v in order else len(order):02d} {v}") if order else col


def planned(specs: Sequence[dict[str, Any]] | None = None) -> pd.DataFrame:
    """The runs the study plan asks for (default its every stage): ``protocol``, ``algo``, ``seed``, ``steps``."""
    from pvp_hitl.sweeps.spec import expand

    rows = [{"protocol": protocol_of(r.config), "algo": r.config["algo"], "seed": int(r.config["seed"]),
             "steps": int(r.config["steps"])} for spec in (all_specs() if specs is None else specs)
            for r in expand(spec)]
    return pd.DataFrame(rows, columns=["protocol", "algo", "seed", "steps"]).drop_duplicates()


def group_table(runs: pd.DataFrame, plan: pd.DataFrame | None = None) -> pd.DataFrame:
    """One row per (protocol, method) of ``runs`` or of ``plan``: ``n`` seeds (``planned`` of them), each
    success's mean / low / high (:func:`success_ci`), each of :data:`OTHER`'s (seed bootstrap), and
    ``status``: "runs" or "not run"."""
    plan = plan if plan is not None else runs.iloc[:0]
    keys = pd.concat([runs[["protocol", "algo", "steps"]], plan[["protocol", "algo", "steps"]]])
    keys = keys.drop_duplicates(["protocol", "algo"]).sort_values(["protocol", "algo"], key=_order_key)
    rows = []
    for protocol, algo, steps in keys.itertuples(index=False):
        g = runs[(runs.protocol == protocol) & (runs.algo == algo)]
        row: dict[str, Any] = {"protocol": protocol, "algo": algo, "steps": int(steps), "n": len(g),
                               "planned": int(((plan.protocol == protocol) & (plan.algo == algo)).sum()),
                               "seeds": " ".join(str(s) for s in sorted(g.seed))}
        for col in SUCCESS:
            row[f"{col}_mean"], row[f"{col}_low"], row[f"{col}_high"] = success_ci(g[col], g.episodes)
        for col in OTHER:
            row[f"{col}_mean"], row[f"{col}_low"], row[f"{col}_high"] = c.bootstrap_ci(g[col])
        row["status"] = "runs" if len(g) else "not run"
        rows.append(row)
    stats = [f"{col}_{s}" for col in (*SUCCESS, *OTHER) for s in ("mean", "low", "high")]
    return pd.DataFrame(rows, columns=["protocol", "algo", "steps", "n", "planned", "seeds", *stats, "status"])


def label(protocol: str, algo: str, steps: int) -> str:
    """A study row's method label in the other tables: the method first (the tables key the paper on it)."""
    human = "no human" if protocol == "none" else f"{protocol} human"
    return f"{algo} (study {f'{steps // 1000}K' if steps % 1000 == 0 else f'{steps} steps'}, {human})"


def table1_rows(dirs: Iterable[Path] | None = None) -> pd.DataFrame:
    """The study's finished runs (default the committed ones) in the columns of ``bench_runs``' Table-1 rows
    (final test scores, as the other rows of those tables), with ``protocol``, ``label`` and ``steps``."""
    runs, _ = read_study(run_dirs(COMMITTED) if dirs is None else dirs)
    return pd.DataFrame({"run": [Path(d).name for d in runs.dir], "algo": runs.algo, "seed": runs.seed,
                         "protocol": runs.protocol, "steps": runs.steps,
                         "label": [label(p, a, s) for p, a, s in zip(runs.protocol, runs.algo, runs.steps,
                                                                     strict=True)],
                         "total_data_usage": runs.steps, "human_data_usage": runs.human_steps,
                         "intervention_rate": runs.human_rate, "crash_events": runs.crash_events,
                         "total_safety_cost": runs.cost_steps, "test_episodic_return": runs.test_return,
                         "test_episodic_cost": runs.test_cost, "test_success_rate": runs["final"]})
