"""What a sweep worker does with its runs (docs/design.md, "Sweeps"): :func:`execute_group` trains,
resumes or picks up a group of runs, one run with the single-run trainer and several with the
batched engine (:mod:`pvp_hitl.run.batched`). It never raises for a failing run: each run gets its
own result dict (``status`` done/failed, ``summary``, ``error``, times, ``worker``, ``mode``).
"""

from __future__ import annotations

import fcntl
import os
import shutil
import socket
import time
import traceback
from contextlib import ExitStack
from pathlib import Path
from typing import Any

from runlog.manifest import read_summary


def _same_config(saved: dict[str, Any], wanted: dict[str, Any], prefix: str = "") -> list[str]:
    """Keys of ``wanted`` whose value differs in ``saved`` (config.toml is the resolved config)."""
    diff = []
    for key, value in wanted.items():
        if isinstance(value, dict):
            diff += _same_config(saved.get(key, {}), value, f"{prefix}{key}.")
        elif saved.get(key) != value:
            diff.append(f"{prefix}{key}: {saved.get(key)!r} != {value!r}")
    return diff


def _prepare(task: dict[str, Any], locks: ExitStack) -> tuple[str, Any]:
    """Lock the run and say what to do: ``("existing", summary)``, ``("resumed", None)`` (its directory
    holds a run of this configuration) or ``("trained", config)`` (start afresh)."""
    from pvp_hitl.config import RunConfig

    out = Path(task["dir"])
    Path(task["lock"]).parent.mkdir(parents=True, exist_ok=True)
    lock = locks.enter_context(open(task["lock"], "w"))  # noqa: SIM115 - closed by the ExitStack
    fcntl.flock(lock, fcntl.LOCK_EX)  # waits for a worker orphaned by a killed driver
    if (out / "summary.json").exists() and not task["fresh"]:
        return "existing", read_summary(out / "summary.json")  # an edited summary fails the run
    if task["fresh"] and out.exists():
        shutil.rmtree(out)
    if (out / "config.toml").exists():
        diff = _same_config(RunConfig.load(out / "config.toml").to_dict(), task["config"])
        if diff:
            raise ValueError(f"{out} holds a run of another configuration ({'; '.join(diff)})")
        evals = out / "eval.csv"
        if evals.exists() and evals.stat().st_size == 0:  # killed before its header was flushed;
            evals.unlink()  # train's resume would fail on it, and it holds nothing
        return "resumed", None
    if out.exists():  # no config.toml: nothing of a run was written yet
        shutil.rmtree(out)
    return "trained", RunConfig.from_dict(task["config"])


def _result(task: dict[str, Any], start: float) -> dict[str, Any]:
    return {"id": task["id"], "started_at": start, "worker": f"{socket.gethostname()}:{os.getpid()}",
            "summary": None, "error": None, "mode": None, "status": "failed"}


def _ended(result: dict[str, Any], start: float) -> dict[str, Any]:
    result["ended_at"] = time.time()
    result["duration"] = result["ended_at"] - start
    return result


def execute(task: dict[str, Any]) -> dict[str, Any]:
    """Train, resume or pick up one run of a sweep; returns its result (never raises for the run)."""
    start = time.time()
    result = _result(task, start)
    try:
        from pvp_hitl.run.trainer import resume, train  # each runs on one torch thread (pvp_hitl.run.threads)

        with ExitStack() as locks:
            mode, value = _prepare(task, locks)
            if mode == "existing":
                result["summary"] = value
            elif mode == "resumed":
                result["summary"] = resume(task["dir"])
            else:
                result["summary"] = train(value, task["dir"])
            result["mode"], result["status"] = mode, "done"
    except Exception:
        result["status"], result["error"] = "failed", traceback.format_exc()
    return _ended(result, start)


def execute_group(tasks: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Run a group of compatible runs (:func:`pvp_hitl.sweeps.driver.group_runs`) in this process; one
    result per task, in order. A run that fails is recorded failed; the others continue."""
    if len(tasks) == 1:
        return [execute(tasks[0])]
    start = time.time()
    results = [_result(task, start) for task in tasks]
    try:
        from pvp_hitl.run.batched import resume_config, train_group

        with ExitStack() as locks:
            members = []  # (index, mode, config)
            for i, task in enumerate(tasks):
                try:
                    mode, value = _prepare(task, locks)
                    if mode == "existing":
                        results[i].update(summary=value, mode=mode, status="done")
                    else:
                        members.append((i, mode, value if mode == "trained" else resume_config(task["dir"])))
                except Exception:
                    results[i]["error"] = traceback.format_exc()
            if members:
                outcomes = train_group([cfg for _, _, cfg in members], [tasks[i]["dir"] for i, _, _ in members],
                                       resume=[mode == "resumed" for _, mode, _ in members])
                for (i, mode, _), outcome in zip(members, outcomes, strict=True):
                    if isinstance(outcome, BaseException):
                        results[i]["error"] = "".join(traceback.format_exception(outcome))
                    else:
                        results[i].update(summary=outcome, mode=mode, status="done")
    except Exception:  # the group could not be built: every run not yet done failed with it
        error = traceback.format_exc()
        for r in results:
            if r["status"] != "done" and r["error"] is None:
                r["error"] = error
    return [_ended(r, start) for r in results]


def _crashed(task_id: str, err: BaseException) -> dict[str, Any]:
    now = time.time()
    tb = "".join(traceback.format_exception(err))
    return {"id": task_id, "status": "failed", "crashed": True, "ended_at": now, "summary": None,
            "error": f"the worker running {task_id} died or could not run it:\n{tb}"}


__all__ = ["execute", "execute_group"]
