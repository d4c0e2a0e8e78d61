"""The committed benchmark runs that the paper figures show beside their own (``bench/results``): the
MetaDrive PVP runs of ``bench/metadrive_pvp.py`` and the learning benchmark's runs of
``bench/experiments/learning.py``.

A committed run is found by its ``provenance.json`` (:mod:`runlog.provenance`: label, command, commit,
human, teacher), never by a list typed here or by its directory's name: :func:`committed_runs` globs them.
The teacher is the run's ``config.toml`` ``task_options.teacher`` where it sets one, else the teacher its
provenance recorded (the task's default), with the version its provenance names (``v2``: MetaDrive's pinned
escape and the novice without its previous action, a code change no config shows) and the human's device
and release rule from ``config.toml``.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.runs import test_rows
from runlog.provenance import FILE, human_text, read_provenance

BENCH_DIR = Path(__file__).resolve().parents[1] / "bench" / "results"
#: the experiments whose runs the figures show: MetaDrive PVP at 40K, and the learning benchmark
METADRIVE, LEARNING = "metadrive_pvp", "learning"
#: the learning benchmark's suites beside the main figure (PVP against RL); ``highway-hl`` feeds table_methods
MAIN_SUITES = ("minigrid", "highway", "highway-td3-300k")


def committed_runs(root: Path = BENCH_DIR) -> pd.DataFrame:
    """One row per run directory under ``root`` with a ``provenance.json``, in the order they were recorded:
    ``name`` (the directory under ``root``), ``dir``, ``task``, ``algo``, ``seed`` (from ``config.toml``),
    ``label``, ``experiment``, ``suite``, ``teacher`` (the module docstring), ``command``, ``commit``,
    ``how`` (command, note and commit in one line)."""
    rows = []
    for path in sorted(root.glob(f"**/{FILE}")):
        d = path.parent
        prov, cfg = read_provenance(d), tomllib.loads((d / "config.toml").read_text())
        teacher = cfg.get("task_options", {}).get("teacher", prov["teacher"])
        version = f" {prov['teacher_version']}" if prov.get("teacher_version") else ""
        note = f"{prov['note']}; " if prov.get("note") else ""
        rows.append({"name": str(d.relative_to(root)), "dir": d, "task": cfg["task"], "algo": cfg["algo"],
                     "seed": cfg["seed"], "label": prov["label"], "experiment": prov.get("experiment", ""),
                     "suite": prov.get("suite", ""), "teacher": teacher + version + human_text(cfg.get("human", {})),
                     "command": prov["command"], "commit": prov["commit"], "date": prov.get("date", ""),
                     "how": f"{prov['command']} ({note}commit {prov['commit']})"})
    columns = ["name", "dir", "task", "algo", "seed", "label", "experiment", "suite", "teacher", "command", "commit",
               "date", "how"]
    return pd.DataFrame(rows, columns=columns).sort_values(["date", "name"], kind="stable", ignore_index=True)


def metadrive_runs() -> pd.DataFrame:
    """:func:`committed_runs` of ``bench/metadrive_pvp.py`` (40K steps)."""
    runs = committed_runs()
    return runs[runs.experiment == METADRIVE].reset_index(drop=True)


def learning_runs(suites: tuple[str, ...] | None = None) -> pd.DataFrame:
    """:func:`committed_runs` of the learning benchmark (all suites, or ``suites``)."""
    runs = committed_runs()
    runs = runs[runs.experiment == LEARNING]
    return runs[runs.suite.isin(suites)].reset_index(drop=True) if suites else runs.reset_index(drop=True)


def sources(runs: pd.DataFrame) -> list[tuple[str, str, list[str], str]]:
    """``(task, label, run names, how)`` per label of ``runs``, for a figure's notes."""
    return [(g.task.iloc[0], label, list(g.name), "; ".join(dict.fromkeys(g.how)))
            for label, g in runs.groupby("label", sort=False)]


COLUMNS = ["task", "algo", "seed", "step", "value", "human_rate"]


def _eval_rows(d: Path, task: str, label: str, name: str, with_human_rate: bool) -> list[dict]:
    """One curve row per test evaluation in ``d/eval.csv`` (none if the run is not there); ``human_rate`` is the
    whole run's, from ``summary.json``, when asked for."""
    if not (d / "eval.csv").exists():
        return []
    rate = np.nan
    if with_human_rate and (d / "summary.json").exists():
        rate = json.loads((d / "summary.json").read_text()).get("intervention_rate", np.nan)
    return [{"task": task, "algo": label, "seed": name, "step": int(r["step"]), "value": float(r["success_rate"]),
             "human_rate": rate} for _, r in test_rows(pd.read_csv(d / "eval.csv")).iterrows()]


def _curves(runs: pd.DataFrame, with_human_rate: bool) -> pd.DataFrame:
    rows = [row for r in runs.itertuples() for row in _eval_rows(r.dir, r.task, r.label, Path(r.name).name,
                                                                 with_human_rate and r.algo == "pvp")]
    return pd.DataFrame(rows, columns=COLUMNS)


def bench_learning_curves() -> pd.DataFrame:
    """Test success per evaluation of the committed learning-benchmark runs beside the main figure (suites
    :data:`MAIN_SUITES`), one row per (task, label, run, step); ``human_rate`` for PVP's runs."""
    return _curves(learning_runs(MAIN_SUITES), True)


def bench_metadrive_curves() -> pd.DataFrame:
    """Test success per evaluation of the committed MetaDrive bench runs (no human rate: one value per run)."""
    return _curves(metadrive_runs(), False)


def _summary_row(d: Path, name: str, how: str) -> dict | None:
    """The Table-1 columns of one committed run, from its ``summary.json`` (committed runs keep no step log)."""
    if not (d / "summary.json").exists():
        return None
    s = json.loads((d / "summary.json").read_text())
    final = s.get("final_eval") or {}
    return {"run": name, "algo": s["algo"], "seed": s["seed"], "total_data_usage": s["total_steps"],
            "human_data_usage": s["human_steps"], "intervention_rate": s["intervention_rate"],
            "crash_events": s.get("crash_events", np.nan), "total_safety_cost": s["total_safety_cost"],
            "test_episodic_return": final.get("episodic_return"), "test_episodic_cost": final.get("episodic_cost"),
            "test_success_rate": final.get("success_rate"), "source": f"{d.relative_to(BENCH_DIR.parents[1])}: {how}"}


def bench_metadrive_rows() -> pd.DataFrame:
    """The Table-1 columns of the committed MetaDrive bench runs; ``teacher`` and ``source`` say how each was made."""
    rows = [{**row, "teacher": r.teacher} for r in metadrive_runs().itertuples()
            if (row := _summary_row(r.dir, Path(r.name).name, r.how)) is not None]
    return pd.DataFrame(rows)


def bench_highway_rows() -> pd.DataFrame:
    """The Table-1 columns of the committed highway learning-benchmark runs (PVP and TD3 beside the main
    figure, the imitation baselines of ``highway-hl``); ``label`` is the curve label, e.g.
    ``"hg-dagger bench 30K"``."""
    runs = learning_runs()
    rows = [{**row, "label": r.label} for r in runs[runs.task == "highway"].itertuples()
            if (row := _summary_row(r.dir, Path(r.name).name, r.how)) is not None]
    return pd.DataFrame(rows)
