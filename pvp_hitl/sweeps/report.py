"""``pvp-hitl report DIR``: one row per configuration of a sweep, the mean over seeds and its interval.

The runs are those of the last spec run into DIR (``meta`` table of the index), the done ones are
aggregated; a configuration is the values of every axis but ``seed`` (``task`` and ``algo`` are added
when they are not axes). Per run:

* the Table-1 metrics of :func:`analysis.metrics.training_metrics` (same definitions as the paper's
  table): human/total data usage, intervention rate, total safety cost, test return/cost/success/route
  completion (NaN without an evaluation);
* the bound check of :func:`analysis.bound.check`, discounted block (the weighting the theorem is
  about): ``S``, ``bound_params`` = (κ + εψ)/(1−γ) with the human's own ε, κ, and the tight verdict
  ``tight`` (holds / violated / inconclusive, the proof's per-step inequality) with its ``tight_margin``,
  tested with the time limit the run records as horizon (``horizon``, ``horizon_source``: see
  :func:`analysis.bound.check`); empty for the RL baselines (``td3``, ``dqn``: no human, so no bound to check).

Columns: the configuration keys, ``n_runs`` (done), ``n_failed``, ``seeds``, ``{m}_mean``, ``{m}_std``
(ddof = 1, NaN for one seed) and ``{m}_low`` / ``{m}_high`` (the 95 % percentile-bootstrap interval of the
mean over seeds, :func:`analysis.seeds.summary`; the point itself for one seed) of each metric,
``tight_holds``, ``tight_violated``, ``tight_inconclusive`` (runs with each verdict) and ``tight_n`` (runs with
a verdict). Written to ``DIR/report.csv`` and ``DIR/report.md`` (each metric ``mean [low, high]``); ``--plot``
adds ``DIR/plots/``: the bound against each swept human parameter (per algo when algo is swept), learning
curves and intervention rate.
"""

from __future__ import annotations

import json
import math
import sqlite3
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from analysis.seeds import INTERVAL, finite, fmt_ci, summary
from human_models.params import NUMERIC_PARAM_NAMES
from pvp_hitl.learners.variants import ALGOS
from pvp_hitl.sweeps.index import Index

BOUND_COLUMNS = ("S", "bound_params", "tight_margin")
#: the evaluation selected on validation (summary.json's best_eval): its validation and its test success
SELECTED_COLUMNS = ("val_success", "selected_success")
VERDICTS = ("holds", "violated", "inconclusive")
HUMAN_PARAMS = tuple(f"human.{name}" for name in NUMERIC_PARAM_NAMES)


def _key(value: Any) -> Any:
    return json.dumps(value) if isinstance(value, list | dict) else value


def run_rows(out: str | Path, *, allow_edited: bool = False) -> tuple[pd.DataFrame, list[str]]:
    """Per run of the sweep in ``out``: status, axis values, metrics and bound; and the grouping keys.

    A done run whose files differ from what its summary sealed refuses the report (ValueError naming the
    file) unless ``allow_edited``; its warnings (edited, or unverifiable) are in the ``warnings`` column."""
    from analysis.metrics import TABLE_COLUMNS, training_metrics
    from analysis.runs import EditedRunError, load_run

    out = Path(out)
    index = Index(out / "index.sqlite", readonly=True)
    try:
        axes = index.meta("axes", [])
        ids = index.meta("run_ids")
        rows = index.rows(ids)
    except sqlite3.DatabaseError as err:
        raise ValueError(f"the sweep index {out / 'index.sqlite'} is unreadable ({err}); "
                         "re-run the sweep command to rebuild the runs it lists") from None
    finally:
        index.close()
    if not rows:
        raise ValueError(f"the sweep index in {out} holds no runs")
    group = [k for k in ("task", "algo") if k not in axes] + [k for k in axes if k != "seed"]
    records = []
    for run_id, row in rows.items():
        config, values = json.loads(row["config"]), json.loads(row["axes"])
        rec: dict[str, Any] = {"id": run_id, "status": row["status"], "seed": config.get("seed"),
                               "dir": str(out / "runs" / run_id)}
        for k in group:
            rec[k] = _key(values[k] if k in values else config.get(k))
        if row["status"] == "done":
            try:
                run = load_run(rec["dir"], allow_edited=allow_edited)
                metrics = training_metrics(run)
            except EditedRunError as err:  # not a result to average: refused, not skipped
                raise ValueError(f"run {run_id}: {err}") from None
            except (OSError, ValueError) as err:  # a done run whose files are gone or damaged: skip it
                rec.update(status="broken", error=str(err))
                records.append(rec)
                continue
            rec.update({c: metrics[c] for c in TABLE_COLUMNS})
            best = (run.summary or {}).get("best_eval") or {}
            rec["val_success"] = float((best.get("val") or {}).get("success_rate", math.nan))
            rec["selected_success"] = float(best.get("success_rate", math.nan))
            rec["mismatches"] = len(metrics["mismatches"])
            rec["warnings"] = run.warnings
            rec.update(_bound(run, str(config.get("algo"))))
        records.append(rec)
    return pd.DataFrame(records), group


def _bound(run_dir: Any, algo: str) -> dict[str, Any]:
    """The discounted bound columns of one done run, or ``bound_error`` saying why there are none."""
    from analysis.bound import check

    variant = ALGOS.get(algo)
    if variant is not None and not variant.human:  # S would be the novice's own violations, the bound 0
        return {"bound_error": f"no human in the loop ({algo}): the bound does not apply"}
    try:
        report = check(run_dir)
        disc = report.discounted
    except ValueError as err:  # e.g. a log without one complete episode: no bound, the rest stands
        return {"bound_error": str(err)}
    tight = report.tight.verdict if report.tight is not None else None
    return {"S": disc.S.value, "bound_params": disc.bound_params.value, "tight": tight,
            "tight_margin": report.tight.margin.value if report.tight is not None else math.nan,
            "horizon": report.horizon, "horizon_source": report.horizon_source}


def aggregate(df: pd.DataFrame, group: list[str]) -> pd.DataFrame:
    """One row per configuration: counts, seeds, and each metric's mean, std and interval over seeds."""
    from analysis.metrics import TABLE_COLUMNS

    metrics = [*TABLE_COLUMNS, *SELECTED_COLUMNS, *BOUND_COLUMNS]
    for m in (*metrics, "tight"):
        if m not in df.columns:
            df[m] = np.nan
    keys = group or ["_all"]
    df = df.assign(_all="all") if not group else df
    out = []
    for values, sub in df.groupby(keys, sort=True, dropna=False):
        values = values if isinstance(values, tuple) else (values,)
        done = sub[sub["status"] == "done"]
        row: dict[str, Any] = dict(zip(keys, values, strict=True)) if group else {}
        row.update(n_runs=len(done), n_failed=int(sub["status"].isin(("failed", "broken")).sum()),
                   seeds=" ".join(str(s) for s in sorted(done["seed"].tolist())))
        for m in metrics:
            stats = summary(pd.to_numeric(done[m], errors="coerce"))
            row.update({f"{m}_{k}": stats[k] for k in ("mean", "std", "low", "high")})
        verdicts = [v for v in done["tight"] if isinstance(v, str)]
        for name in VERDICTS:
            row[f"tight_{name}"] = sum(v == name for v in verdicts)
        row["tight_n"] = len(verdicts)
        out.append(row)
    return pd.DataFrame(out)


def to_markdown(table: pd.DataFrame, group: list[str], broken: pd.DataFrame | None = None) -> str:
    """The report as Markdown: one row per configuration, each metric ``mean [low, high]`` over seeds."""
    from analysis.metrics import TABLE_COLUMNS
    from analysis.tables import markdown

    metrics = [c for c in (*TABLE_COLUMNS, *SELECTED_COLUMNS, *BOUND_COLUMNS) if f"{c}_mean" in table.columns]
    rows = []
    for _, r in table.iterrows():
        row = {k: str(r[k]) for k in group} | {"runs": int(r["n_runs"]), "failed": int(r["n_failed"])}
        for m in metrics:
            spec = ".3g" if not math.isfinite(r[f"{m}_mean"]) or abs(r[f"{m}_mean"]) < 1000 else ".0f"
            row[m] = fmt_ci(r[f"{m}_mean"], r[f"{m}_low"], r[f"{m}_high"], spec=spec)
        row["tight (holds/violated/inconclusive)"] = (
            "–" if not r["tight_n"] else "/".join(str(int(r[f"tight_{v}"])) for v in VERDICTS))
        rows.append(row)
    note = (f"Mean [{INTERVAL}] of the done runs; report.csv also has the std (ddof = 1). Metrics: "
            "analysis.metrics.training_metrics; S, bound_params = (κ + εψ)/(1−γ), tight_margin and the tight verdict "
            "counts (runs that hold / are violated / are inconclusive): analysis.bound.check, discounted weighting.")
    return "\n".join(["# Sweep report", "", markdown(pd.DataFrame(rows)), "", note, "", *_broken_lines(broken)])


def _broken_lines(broken: pd.DataFrame | None) -> list[str]:
    if broken is None or broken.empty:
        return []
    return ["## Skipped runs (done in the index, but their files cannot be read)", "",
            *[f"- {r['id']}: {r['error']}" for _, r in broken.iterrows()], ""]


def _warned_lines(warned: list[tuple[str, str]]) -> str:
    if not warned:
        return ""
    return "\n".join(["## Runs included with a warning (unverified, or edited and allowed)", "",
                      *[f"- {run_id}: {w}" for run_id, w in warned], ""]) + "\n"


def plots(df: pd.DataFrame, group: list[str], out: Path) -> list[Path]:
    """The analysis package's standard figures for the done runs, in ``out/plots``.

    A figure that cannot be drawn (e.g. no evaluation to draw learning curves from) is skipped with a
    warning on stderr; the others are still drawn.
    """
    from analysis.plots import plot_bound_sweep, plot_intervention_rate, plot_learning_curves

    done = df[df["status"] == "done"]
    if done.empty:
        return []
    dirs = done["dir"].tolist()
    bounded = done[done["S"].notna()] if "S" in done.columns else done.iloc[:0]  # runs with a human
    by = "algo" if "algo" in group and done["algo"].nunique() > 1 else None
    leaf = next((a.split(".")[1] for a in group if a.startswith("human.")), None)
    curve_group = by or ("algo" if leaf is None else leaf)
    jobs = []
    for axis in (a for a in HUMAN_PARAMS if a in group and not bounded.empty):
        x = axis.split(".")[1]
        for algo in ([None] if by is None else sorted(bounded["algo"].unique())):
            sel = bounded["dir"].tolist() if algo is None else bounded.loc[bounded["algo"] == algo, "dir"].tolist()
            name = f"bound_{x}.png" if algo is None else f"bound_{x}_{algo}.png"
            jobs.append((plot_bound_sweep, (sel, x, out / "plots" / name), {}))
    jobs.append((plot_learning_curves, (dirs, out / "plots" / "learning_curves.png"), {"group_by": curve_group}))
    jobs.append((plot_intervention_rate, (dirs, out / "plots" / "intervention_rate.png"),
                 {"group_by": curve_group, "window": 50}))
    written = []
    for func, args, kwargs in jobs:
        try:
            written.append(func(*args, **kwargs))
        except ValueError as err:
            print(f"pvp-hitl report: skipped {Path(args[-1]).name}: {err}", file=sys.stderr)
    return written


def tuned(df: pd.DataFrame, group: list[str], axis: str) -> pd.DataFrame:
    """One row per configuration of the other axes: ``axis``'s value chosen on validation
    (:func:`analysis.selection.choose_on_validation`: the highest mean ``val_success`` over the seeds every value
    has) and :func:`aggregate`'s statistics of the chosen value's runs on those seeds, with ``validation`` (each
    value's mean validation success). ``selected_success`` is then the test score of a choice that never saw
    the test scenes. ``held_out_success`` leaves one seed out as well (:func:`analysis.selection.held_out_scores`):
    the mean over seeds of each seed's ``selected_success`` at the value chosen on the other seeds
    (``held_out_choices``, in seed order), so that no seed's score took part in choosing its value."""
    from analysis.selection import choose_on_validation, held_out_scores, runs_at

    if axis not in group:
        swept = [k for k in group if k not in ("task", "algo")]
        raise ValueError(f"--tune {axis}: not an axis of the sweep (its axes: {', '.join(swept) or 'none'})")
    done = df[df["status"] == "done"]
    by = [k for k in group if k != axis]
    choice = choose_on_validation(done, by, axis, val="val_success")
    parts, shown, held = [], {}, {}
    for _, ch in choice.iterrows():
        parts.append(runs_at(done, ch, by, axis, ch["chosen"]))
        key = tuple(ch[k] for k in by)
        shown[key] = ", ".join(f"{v}: {m:.3g}" for v, m in ch["validation"].items())
        scored = held_out_scores(done, ch, by, axis, "selected_success", val="val_success")
        kept = finite([x for _, x in scored])
        held[key] = (float(kept.mean()) if len(kept) else math.nan,
                     ", ".join("–" if v is None else str(v) for v, _ in scored))
    table = aggregate(pd.concat(parts) if parts else done.iloc[:0], group)
    keys = [tuple(r[k] for k in by) for _, r in table.iterrows()]
    table["validation"] = [shown.get(k, "") for k in keys]
    table["held_out_success"] = [held.get(k, (math.nan, ""))[0] for k in keys]
    table["held_out_choices"] = [held.get(k, (math.nan, ""))[1] for k in keys]
    return table


def report(out: str | Path, *, plot: bool = False, allow_edited: bool = False, tune: str | None = None
           ) -> pd.DataFrame:
    """Aggregate the sweep in ``out``; writes ``report.csv`` and ``report.md`` (and plots); returns the table.
    A run whose files were edited refuses it unless ``allow_edited`` (:func:`run_rows`). With ``tune`` (an
    axis), also ``report_tuned.csv`` and ``report_tuned.md``: :func:`tuned`."""
    out = Path(out)
    df, group = run_rows(out, allow_edited=allow_edited)
    table = aggregate(df, group)
    if tune is not None:
        best = tuned(df, group, tune)
        best.to_csv(out / "report_tuned.csv", index=False)
        shown = best.assign(held_out_success=[f"{x:.3g}" for x in best["held_out_success"]])
        note = (f"{tune} chosen per configuration of the other axes on validation: the value with the highest mean "
                "val_success (the validation success of each run's evaluation selected on validation) over the "
                "seeds every value has; a tie takes the first value in sorted order. Each row is the chosen value's "
                "runs on those seeds; selected_success is their test success, which the choice never saw. "
                "validation: each value's mean val_success. held_out_success: each seed scored at the value chosen "
                "on the other seeds (held_out_choices, in seed order; leave one seed out), averaged over seeds.")
        text = to_markdown(shown, [*group, "validation", "held_out_choices", "held_out_success"])
        (out / "report_tuned.md").write_text(text.replace(
            "# Sweep report", f"# Sweep report, {tune} chosen on validation", 1) + "\n" + note + "\n")
    broken = df[df["status"] == "broken"]
    for _, r in broken.iterrows():
        print(f"pvp-hitl report: skipped {r['id']}: {r['error']}", file=sys.stderr)
    warned = [(r["id"], w) for _, r in df.iterrows() if isinstance(r.get("warnings"), list) for w in r["warnings"]]
    for run_id, w in warned:
        print(f"pvp-hitl report: warning: {run_id}: {w}", file=sys.stderr)
    table.to_csv(out / "report.csv", index=False)
    (out / "report.md").write_text(to_markdown(table, group, broken) + _warned_lines(warned))
    if plot:
        plots(df, group, out)
    return table


__all__ = ["SELECTED_COLUMNS", "aggregate", "plots", "report", "run_rows", "to_markdown", "tuned"]
