"""What a sweep worker does with its runs (docs/design.md, "Sweeps"): :func:`execute_group` trains,
resumes or picks up a group of runs, one run with the single-run trainer and several with the
batched engine (:mod:`pvp_hitl.run.batched`). It never raises for a failing run: each run gets its
own result dict (``status`` done/failed, or pending for a run a stop signal checkpointed, ``summary``,
``error``, times, ``worker``, ``mode``, and ``note``: what was moved aside). Nothing of a run directory
is deleted: one that cannot be resumed is moved to ``runs/<id>.damaged-N`` and the run starts afresh.
"""

from __future__ import annotations

import json
import os
import re
import socket
import time
import traceback
from contextlib import ExitStack
from pathlib import Path
from typing import Any

from filelock import FileLock

from runlog.manifest import read_summary

ENV_PREFIX = "PVP_HITL_"  # the project's environment variables (PVP_HITL_METADRIVE_OFFLINE, ...)


def project_env() -> dict[str, str]:
    """This process's :data:`ENV_PREFIX` variables: what the driver hands each task (``task["env"]``)."""
    return {k: v for k, v in os.environ.items() if k.startswith(ENV_PREFIX)}


def adopt_env(env: dict[str, str] | None) -> None:
    """Make this worker's :data:`ENV_PREFIX` variables the driver's ``env`` (None: leave them). A pool's worker
    is forked from a fork server that started with the environment of the driver's first sweep, so a variable
    the driver set since (a test's ``monkeypatch.setenv``, a notebook's ``os.environ``) would not reach it."""
    if env is None:
        return
    for key in [k for k in os.environ if k.startswith(ENV_PREFIX) and k not in env]:
        del os.environ[key]
    os.environ.update(env)


def _same_config(saved: dict[str, Any], wanted: dict[str, Any], prefix: str = "") -> list[str]:
    """Keys of ``wanted`` whose value differs in ``saved`` (config.toml is the resolved config)."""
    diff = []
    for key, value in wanted.items():
        if isinstance(value, dict):
            diff += _same_config(saved.get(key, {}), value, f"{prefix}{key}.")
        elif saved.get(key) != value:
            diff.append(f"{prefix}{key}: {saved.get(key)!r} != {value!r}")
    return diff


def _read_summary(out: Path) -> dict[str, Any] | None:
    try:
        summary = json.loads((out / "summary.json").read_text())
    except (OSError, ValueError):
        return None
    return summary if isinstance(summary, dict) else None


def move_aside(out: Path, why: str) -> str:
    """Rename the run directory ``out`` to ``<name>.damaged-N`` (N one above any before); the line that says so."""
    taken = [int(m.group(1)) for p in out.parent.glob(f"{out.name}.damaged-*")
             if (m := re.fullmatch(re.escape(out.name) + r"\.damaged-(\d+)", p.name))]
    target = out.with_name(f"{out.name}.damaged-{max(taken, default=0) + 1}")
    os.rename(out, target)
    return f"moved {out} aside to {target.name} ({why}); the run starts afresh"


def _damage(out: Path, fresh: bool) -> str | None:
    """Why the run directory ``out`` cannot be continued (it is moved aside), or None."""
    from pvp_hitl.run.rundir import CHECKPOINTS, directory_entries, logged_rows

    if not directory_entries(out):  # missing, or only its lock and temporary files of killed writes
        return None
    if (out / "summary.json").exists() and _read_summary(out) is None:
        return "its summary.json cannot be read"
    if fresh:
        return "a failed run, run again from the start"
    if not (out / "config.toml").exists():
        return "it has no config.toml"
    if not any((out / name).exists() for name in CHECKPOINTS) and logged_rows(out):
        return "it has logged steps but no checkpoint to resume them from"
    return None


def _prepare(task: dict[str, Any], locks: ExitStack) -> tuple[str, Any, str | None]:
    """Lock the run and say what to do: ``("existing", summary)``, ``("resumed", None)`` (its directory
    holds a run of this configuration, unfinished or stopped by a signal) or ``("trained", config)`` (start
    afresh); third, the line saying that a damaged directory was moved aside, or None."""
    from pvp_hitl.config import RunConfig
    from pvp_hitl.run.signals import interrupted

    out = Path(task["dir"])
    Path(task["lock"]).parent.mkdir(parents=True, exist_ok=True)
    locks.enter_context(FileLock(task["lock"]))  # waits for a worker orphaned by a killed driver
    summary = _read_summary(out)
    if summary is not None and not interrupted(summary) and not task["fresh"]:
        return "existing", read_summary(out / "summary.json"), None  # an edited summary fails the run
    why = _damage(out, task["fresh"])
    note = move_aside(out, why) if why else None
    if (out / "config.toml").exists():
        diff = _same_config(RunConfig.load(out / "config.toml", saved=True).to_dict(), task["config"])
        if diff:
            raise ValueError(f"{out} holds a run of another configuration ({'; '.join(diff)})")
        evals = out / "eval.csv"
        if evals.exists() and evals.stat().st_size == 0:  # killed before its header was flushed;
            evals.unlink()  # train's resume would fail on it, and it holds nothing
        return "resumed", None, note
    return "trained", RunConfig.from_dict(task["config"]), note  # nothing, or temporary files: train clears them


def _result(task: dict[str, Any], start: float) -> dict[str, Any]:
    return {"id": task["id"], "started_at": start, "worker": f"{socket.gethostname()}:{os.getpid()}",
            "summary": None, "error": None, "mode": None, "status": "failed", "note": None}


def _trained(result: dict[str, Any], summary: dict[str, Any], mode: str) -> None:
    """Record a run that trained to its end (done) or that a stop signal checkpointed (pending)."""
    from pvp_hitl.run.signals import interrupted

    result.update(summary=summary, mode=mode, status="pending" if interrupted(summary) else "done")


def _ended(result: dict[str, Any], start: float) -> dict[str, Any]:
    result["ended_at"] = time.time()
    result["duration"] = result["ended_at"] - start
    return result


def execute(task: dict[str, Any]) -> dict[str, Any]:
    """Train, resume or pick up one run of a sweep; returns its result (never raises for the run)."""
    adopt_env(task.get("env"))
    start = time.time()
    result = _result(task, start)
    try:
        from pvp_hitl.run.trainer import resume, train  # each runs on one torch thread (pvp_hitl.run.threads)

        with ExitStack() as locks:
            mode, value, result["note"] = _prepare(task, locks)
            if mode == "existing":
                summary = value
            elif mode == "resumed":
                summary = resume(task["dir"])
            else:
                summary = train(value, task["dir"])
            _trained(result, summary, mode)
    except Exception:
        result["status"], result["error"] = "failed", traceback.format_exc()
    return _ended(result, start)


def execute_group(tasks: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Run a group of compatible runs (:func:`pvp_hitl.sweeps.driver.group_runs`) in this process; one
    result per task, in order. A run that fails is recorded failed; the others continue."""
    if len(tasks) == 1:
        return [execute(tasks[0])]
    adopt_env(tasks[0].get("env"))  # one driver's tasks: one environment
    start = time.time()
    results = [_result(task, start) for task in tasks]
    try:
        from pvp_hitl.run.batched import resume_config, train_group

        with ExitStack() as locks:
            members = []  # (index, mode, config)
            for i, task in enumerate(tasks):
                try:
                    mode, value, results[i]["note"] = _prepare(task, locks)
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
                        _trained(results[i], outcome, mode)
    except Exception:  # the group could not be built: every run not yet done failed with it
        error = traceback.format_exc()
        for r in results:
            if r["status"] != "done" and r["error"] is None:
                r["error"] = error
    return [_ended(r, start) for r in results]


def crashed_result(task_id: str, err: BaseException) -> dict[str, Any]:
    """The result of a run whose worker died or could not run it (the backends record it failed)."""
    now = time.time()
    tb = "".join(traceback.format_exception(err))
    return {"id": task_id, "status": "failed", "crashed": True, "ended_at": now, "summary": None,
            "error": f"the worker running {task_id} died or could not run it:\n{tb}"}


__all__ = ["ENV_PREFIX", "adopt_env", "crashed_result", "execute", "execute_group", "project_env"]
