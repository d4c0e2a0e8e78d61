"""Evaluation of the novice alone (no human) on a task's validation and test seeds, and its log
``eval.csv`` (docs/design.md, "Runs").

Each evaluation plays the first ``episodes`` seeds of the validation split (``val_seeds``) and of the
test split (``test_seeds``); ``eval.csv`` holds one row per split, the validation row first, with the
split named in the ``split`` column. Model selection (:func:`select_best`) reads the validation rows
only, so a reported "best" test score is the test score of the checkpoint chosen on validation,
never a maximum over the test seeds.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from pvp_hitl.tasks import Task
from runlog.atomic import naming, write_text

EVAL_KEYS = ("success_rate", "episodic_return", "episodic_cost", "route_completion")
EVAL_COLUMNS = ("step", "split", *EVAL_KEYS, "q_behavior", "q_novice")
SPLITS = ("val", "test")  # the order of an evaluation's rows


def split_seeds(task: Task, split: str) -> range:
    """The episode seeds of ``split``: "val" (model selection) or "test" (reported scores)."""
    if split == "val":
        return task.val_seeds
    if split == "test":
        return task.test_seeds
    raise ValueError(f"evaluation split must be one of {', '.join(SPLITS)}, got {split!r}")


def evaluate(task: Task, policy: Callable[[Any], Any], episodes: int, split: str = "test") -> dict[str, float]:
    """Run ``policy`` on the first ``episodes`` seeds of ``split`` of ``task``; mean success rate,
    episodic task return, episodic cost and final route completion.

    The novice alone: the task's own ``reset`` and ``step``, so no human, no state snapshot and no
    oracle run (a shared-control step with ``NoHuman`` would build ``task.state()`` and ask the oracle
    for labels no row reads; issue 29). A policy that needs the snapshot (an expert) asks ``task.state()``
    itself. The episodes, and so the rows, are those of ``NoviceEnv(task, NoHuman(), seeds=split)``."""
    if episodes <= 0:
        raise ValueError(f"evaluation episodes must be positive, got {episodes}")
    seeds = split_seeds(task, split)
    returns, costs, successes, completions = [], [], [], []
    for k in range(episodes):
        obs, _ = task.reset(seed=int(seeds[k % len(seeds)]))
        ret = cost = 0.0
        while True:
            obs, reward, terminated, truncated, info = task.step(policy(obs))
            ret += reward
            cost += info["cost"]
            if terminated or truncated:
                break
        returns.append(ret)
        costs.append(cost)
        successes.append(float(info["success"]))
        completions.append(float(info["route_completion"]))
    return {
        "success_rate": float(np.mean(successes)),
        "episodic_return": float(np.mean(returns)),
        "episodic_cost": float(np.mean(costs)),
        "route_completion": float(np.mean(completions)),
    }


def evaluate_splits(task: Task, policy: Callable[[Any], Any], episodes: int, step: int,
                    extra: dict[str, float]) -> list[dict[str, Any]]:
    """One evaluation's rows of ``eval.csv``: :func:`evaluate` on each split of :data:`SPLITS` (validation first)
    at training step ``step``, each row with ``extra`` (the Q values)."""
    return [{"step": step, "split": split, **evaluate(task, policy, episodes, split), **extra} for split in SPLITS]


def select_best(evals: list[dict[str, Any]]) -> dict[str, Any] | None:
    """The evaluation chosen on the validation split: the highest (success rate, return) of the
    validation rows, the earliest on ties; returns its step, its test scores and its validation
    scores (None without validation rows)."""
    val = [r for r in evals if r.get("split") == "val"]
    if not val:
        return None
    best = max(val, key=lambda r: (r["success_rate"], r["episodic_return"]))
    test = next((r for r in evals if r.get("split") == "test" and r["step"] == best["step"]), None)
    return {"step": best["step"], "selected_on": "val", "scores_of": "test",
            **{k: (test[k] if test else float("nan")) for k in EVAL_KEYS},
            "val": {k: best[k] for k in EVAL_KEYS}}


def best_on_test(evals: list[dict[str, Any]]) -> dict[str, Any] | None:
    """The paper's statistic, "the performance of the best checkpoint" (§5): the highest (success rate,
    return) of the *test* rows, the earliest on ties. It selects on the scores it reports, so it is
    optimistic, and marked so; the fair number is :func:`select_best`'s."""
    test = [r for r in evals if r.get("split") == "test"]
    if not test:
        return None
    best = max(test, key=lambda r: (r["success_rate"], r["episodic_return"]))
    return {"step": best["step"], "selected_on": "test", "optimistic": True, **{k: best[k] for k in EVAL_KEYS}}


def run_summary(cfg: Any, counters: dict[str, Any], evals: list[dict[str, Any]], steps_per_second: float,
                elapsed: float, stopped_by: str | None) -> dict[str, Any]:
    """``summary.json`` of a run: its counters, ``final_eval`` (the last test evaluation), ``best_eval``
    (:func:`select_best`: chosen on validation, with its test scores), ``best_on_test`` (:func:`best_on_test`:
    the paper's optimistic statistic) and ``stopped_by`` (None for a run that reached its steps,
    ``"human"``, or the signal that stopped it), ``wall_time`` and ``cpu_time`` (seconds over every segment
    of a resumed run; ``cpu_time`` is the training process's and its descendants' (a simulator, evaluation workers:
    :func:`runlog.cpu.tree_cpu_time`), ``cpu_scope`` says so: "process tree", or "process" for a run from before
    the descendants were counted, "mixed" for one resumed across the change; a group of K runs
    trained in one process, ``group_size`` K, shares one process: each of its runs records the whole of it),
    ``evaluations`` and ``eval_wall_time`` (the timed evaluations and their wall seconds where they ran: in
    this process, or the workers' summed over the splits; None for a run from before they were counted) and
    ``cpus`` (:func:`runlog.cpu.cpu_model` of each CPU its segments ran on, in order; None before it was recorded:
    the machine of its timings, and of its bit identity, which holds per CPU)."""
    c = counters
    tests = [r for r in evals if r.get("split") == "test"]
    return {
        "task": cfg.task, "algo": cfg.algo, "seed": cfg.seed,
        "total_steps": c["step"], "human_steps": int(c["human_steps"]),
        "intervention_rate": c["human_steps"] / max(c["step"], 1),
        "total_safety_cost": float(c["cost"]), "crash_events": int(c.get("crash_events", 0)),
        "episodes": c["episodes_done"],
        "train_success_rate": c["successes"] / max(c["episodes_done"], 1),
        "final_eval": {k: tests[-1][k] for k in EVAL_KEYS} if tests else None, "best_eval": select_best(evals),
        "best_on_test": best_on_test(evals),
        "stopped_by_human": stopped_by == "human", "stopped_by": stopped_by,
        "steps_per_second": steps_per_second, "wall_time": elapsed,
        "cpu_time": c.get("cpu_time"), "cpu_scope": c.get("cpu_scope", "process"), "group_size": c.get("group_size", 1),
        "evaluations": c.get("evaluations"), "eval_wall_time": c.get("eval_wall_time"), "cpus": c.get("cpus"),
    }


class EvalLog:
    """``eval.csv``: one row of :data:`EVAL_COLUMNS` per evaluation, flushed at once.

    Args:
        path: the CSV file; created with its header if missing or empty, appended to otherwise.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._file = open(self.path, "a", newline="")  # noqa: SIM115 - closed in close()
        self._writer = csv.writer(self._file)
        if self._file.tell() == 0:
            self._writer.writerow(EVAL_COLUMNS)
            self._file.flush()

    def write(self, row: dict[str, float]) -> None:
        with naming(self.path):  # a full disk names the file
            self._writer.writerow([row[k] for k in EVAL_COLUMNS])
            self._file.flush()

    def close(self) -> None:
        self._file.close()


def check_eval_log(path: str | Path, evals: list[dict[str, Any]], step: int) -> None:
    """Refuse to resume over an ``eval.csv`` that does not hold the evaluations a checkpoint taken after
    ``step`` steps recorded (``evals``): someone else's file, or one cut or replaced. Nothing is changed."""
    path = Path(path)
    expected = [int(r["step"]) for r in evals]
    found: list[int] = []
    if path.exists() and path.stat().st_size:
        try:
            with open(path, newline="") as f:
                rows = list(csv.reader(f))
            if tuple(rows[0]) != EVAL_COLUMNS:
                raise ValueError(f"its header is not {','.join(EVAL_COLUMNS)}")
            found = [int(float(r[0])) for r in rows[1:] if r and int(float(r[0])) <= step]
        except (ValueError, IndexError, UnicodeDecodeError) as err:
            raise ValueError(f"{path} is not this run's evaluation log ({err}); the run cannot be resumed over "
                             "it (nothing was changed)") from None
    if found != expected:
        raise ValueError(f"{path} holds {len(found)} evaluation rows up to step {step} but the checkpoint holds "
                         f"{len(expected)}: it is not this run's evaluation log; the run cannot be resumed over it "
                         "(nothing was changed)")


def truncate_eval_log(path: str | Path, step: int, total_steps: int) -> None:
    """Keep the header and the rows of evaluations at or before ``step`` (and before the final one at
    ``total_steps``): what a checkpoint taken after ``step`` steps had seen. Replaced atomically."""
    path = Path(path)
    if not path.exists():
        return
    with open(path, newline="") as f:
        rows = list(csv.reader(f)) or [list(EVAL_COLUMNS)]  # a run killed before its header was flushed
    keep = [rows[0]]
    for line, r in enumerate(rows[1:], start=2):
        if not r:  # a blank line (kept out; the resume that allowed an edited file said so)
            continue
        try:
            at = int(float(r[0]))
        except ValueError:
            raise ValueError(f"{path}: line {line}, column step holds {r[0]!r}, not a step") from None
        if at <= step and at < total_steps:
            keep.append(r)

    text = io.StringIO()
    csv.writer(text).writerows(keep)
    write_text(path, text.getvalue())
