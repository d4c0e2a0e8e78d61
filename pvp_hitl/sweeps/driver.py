"""The sweep driver: expand a spec, reconcile it with the index, execute what is left (resumable).

One driver per sweep directory at a time (a lock file); see :mod:`pvp_hitl.sweeps.spec` for the
spec, the run ids and the index, and :mod:`pvp_hitl.sweeps.backends` for where runs execute. SIGINT or
SIGTERM stops it cleanly: no new run starts, the running ones end with a checkpoint (their workers follow
the driver's stop request) and stay pending, and :func:`run` raises :class:`~pvp_hitl.run.signals.Stopped`
(docs/design.md, "Stopping a run").
"""

from __future__ import annotations

import json
import sys
from collections import deque
from pathlib import Path
from typing import Any

import pandas as pd
from filelock import FileLock, Timeout
from tqdm import tqdm

from pvp_hitl.learners.variants import ALGOS
from pvp_hitl.run.signals import Stopped, interrupted, stop_now, stop_on_signals, stop_requested
from pvp_hitl.sweeps.backends import make_backend
from pvp_hitl.sweeps.index import STATUSES, Index, Run, iso_time
from pvp_hitl.sweeps.spec import SpecError, expand, load_spec, mixed_precision_warning
from pvp_hitl.sweeps.worker import project_env
from runlog.manifest import EditedRunError, read_summary
from runlog.progress import progress as progress_display


def _lock(out: Path) -> FileLock:
    """The driver's lock on ``out/.sweep.lock``, held for its lifetime (one try: a second driver is refused)."""
    lock = FileLock(out / ".sweep.lock", timeout=0)
    try:
        lock.acquire()
    except Timeout:
        raise RuntimeError(f"another sweep driver is running on {out}") from None
    return lock


def _reconcile(index: Index, runs: list[Run], out: Path, retry_failed: bool) -> list[tuple[Run, bool]]:
    """The runs to execute, each with ``fresh`` (start from scratch); records runs found finished."""
    rows = index.rows()
    todo = []
    for run in runs:
        status, summary_path = rows[run.id]["status"], out / "runs" / run.id / "summary.json"
        summary = None
        if summary_path.exists():
            try:
                summary = read_summary(summary_path)  # a summary edited after its run sealed it is not adopted
            except EditedRunError as err:  # a done run keeps the summary its worker reported (the report refuses it)
                if status == "done":
                    continue
                if not retry_failed:
                    index.update(run.id, status="failed", error=f"{err}; not recorded as done")
                    continue
            except (OSError, ValueError):
                summary = None
        if summary is not None and not interrupted(summary):  # a run a signal stopped is resumed
            if status != "done":  # finished, but the driver died before recording it
                index.update(run.id, status="done", summary=json.dumps(summary), error=None,
                             ended_at=iso_time(summary_path.stat().st_mtime))
            continue
        if status == "failed" and not retry_failed:
            continue
        fresh = status == "failed" or (summary_path.exists() and summary is None)  # retried, or a corrupt summary
        index.update(run.id, status="pending")
        todo.append((run, fresh))
    return todo


def run(spec: str | Path | dict[str, Any], out: str | Path, backend: str = "local", workers: int | None = None,
        address: str | None = None, retry_failed: bool = False, progress: bool = True,
        batch: int | None = None) -> pd.DataFrame:
    """Run (or resume) the sweep ``spec`` into ``out``; returns the index rows of its runs.

    Args:
        spec: a TOML path or a dict (see the module docstring).
        out: the sweep directory (``runs/``, ``index.sqlite``).
        backend: ``"local"`` (process pool) or ``"ray"``.
        workers: parallel runs; default ``os.cpu_count()`` (local) or the cluster's CPUs (Ray).
        address: a Ray cluster to join (``host:port``, ``ray://host:port`` or ``auto``); None starts a
            local Ray instance.
        retry_failed: run failed runs again, from scratch.
        progress: show a progress bar over runs.
        batch: train up to this many compatible runs together in one process (:func:`group_runs`); None =
            the spec's ``batch`` (default 1: one run per process).
    """
    raw = load_spec(spec)
    runs = expand(spec)  # errors of a spec file name it
    warn_mixed_precision(runs)
    batch = raw["batch"] if batch is None else batch
    if not isinstance(batch, int) or isinstance(batch, bool) or batch < 1:
        raise SpecError(f"batch must be a positive integer, got {batch!r}")
    out = Path(out).resolve()
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise SpecError(f"workers must be a positive integer, got {workers!r}")
    if backend == "local" and address is not None:
        raise SpecError("--address is for the ray backend")
    be = make_backend(backend, workers, address)  # checks ray and the address before any run
    aborted = True
    try:
        (out / "runs").mkdir(parents=True, exist_ok=True)
        (out / "locks").mkdir(exist_ok=True)
        lock = _lock(out)
        try:
            index = Index(out / "index.sqlite")
            try:
                index.add(runs, raw)
                todo = _reconcile(index, runs, out, retry_failed)
                with stop_on_signals():
                    stopped = _execute(index, be, group_runs(todo, batch), out, [r.id for r in runs], progress)
                aborted = False
                if stopped is not None:
                    raise stopped
                return index.frame([r.id for r in runs])
            finally:
                index.close()
        finally:
            lock.release()
    finally:
        be.shutdown(abort=aborted)


def warn_mixed_precision(runs: list[Run]) -> None:
    """Print :func:`~pvp_hitl.sweeps.spec.mixed_precision_warning` to stderr where the sweep's learners mix
    precisions on this CPU (``run`` and ``pvp-hitl sweep --dry-run``)."""
    warning = mixed_precision_warning(runs)
    if warning is not None:
        print(f"pvp-hitl sweep: warning: {warning}", file=sys.stderr)


def group_runs(todo: list[tuple[Run, bool]], batch: int) -> list[list[tuple[Run, bool]]]:
    """The runs to execute in groups of at most ``batch`` that the batched engine can train together:
    TD3- or DQN-based algorithms whose configurations differ only in ``seed`` and ``[human]`` (docs/design.md,
    "The batched engine"). Any other run is a group of one. Groups keep the order of their first run."""
    if batch <= 1:
        return [[item] for item in todo]
    buckets: dict[str, list[tuple[Run, bool]]] = {}
    for item in todo:
        config = item[0].config
        algo = ALGOS.get(config.get("algo"))
        if algo is not None and algo.base in (None, "td3", "dqn") and not algo.released:
            key = json.dumps({k: v for k, v in config.items() if k not in ("seed", "human")}, sort_keys=True)
        else:
            key = item[0].id
        buckets.setdefault(key, []).append(item)
    return [items[i:i + batch] for items in buckets.values() for i in range(0, len(items), batch)]


def _execute(index: Index, be: Any, groups: list[list[tuple[Run, bool]]], out: Path, ids: list[str],
             progress: bool) -> Stopped | None:
    """Run the groups; returns None when all ran, or :class:`Stopped` after a stop signal wound them down."""
    counts = dict.fromkeys(STATUSES, 0)
    for row in index.rows(ids).values():
        counts[row["status"]] += 1
    finished_before = counts["done"] + counts["failed"]
    pending, inflight, crashes, checkpointed, stop = deque(groups), {}, set(), 0, None
    bar = progress_display(len(ids), initial=finished_before, unit="run", desc="sweep", enabled=progress)
    try:
        while pending or inflight:
            stop = stop_requested()
            if stop is not None:  # no new run; the running ones end with a checkpoint
                pending.clear()
                if not be.stop(stop, now=stop_now()):  # a backend that cannot stop its runs cleanly (Ray)
                    for group in inflight.values():
                        for run, _ in group:
                            index.update(run.id, status="pending")
                    inflight.clear()
                    break
            env = project_env()  # the driver's PVP_HITL_* variables, as they are now, for every worker
            while pending and len(inflight) < be.workers:
                group = pending.popleft()
                tasks = []
                for run, fresh in group:
                    index.start(run.id)
                    tasks.append({"id": run.id, "config": run.config, "dir": str(out / "runs" / run.id),
                                  "lock": str(out / "locks" / f"{run.id}.lock"), "fresh": fresh, "env": env})
                inflight[be.submit(tasks)] = group
            for handle in be.wait(list(inflight), timeout=0.5):
                group = inflight.pop(handle)
                retry = []
                for (run, fresh), res in zip(group, be.result(handle, [r.id for r, _ in group]), strict=True):
                    if res.get("note"):
                        tqdm.write(f"pvp-hitl sweep: {res['note']}", file=sys.stderr)
                    if res.get("crashed") and stop is not None:  # died while stopping: resumed next time
                        index.update(run.id, status="pending")
                        continue
                    if res.get("crashed") and run.id not in crashes:  # the worker process died: try once more
                        crashes.add(run.id)
                        retry.append((run, fresh))
                        continue
                    if res["status"] == "pending":  # a stop signal ended it with a checkpoint: resumed next time
                        index.update(run.id, status="pending", worker=res.get("worker"), mode=res.get("mode"),
                                     error=None, summary=None)
                        checkpointed += 1
                        continue
                    index.update(run.id, status=res["status"], started_at=iso_time(res.get("started_at")),
                                 ended_at=iso_time(res["ended_at"]), duration=res.get("duration"),
                                 worker=res.get("worker"), mode=res.get("mode"), error=res.get("error"),
                                 summary=json.dumps(res["summary"]) if res.get("summary") is not None else None)
                    counts[res["status"]] += 1
                    bar.update(1)
                if retry:
                    pending.appendleft(retry)
            bar.set_postfix(done=counts["done"], failed=counts["failed"], running=sum(map(len, inflight.values())),
                            refresh=False)
            bar.refresh()
    except BaseException:
        for group in inflight.values():  # interrupted: these will be resumed by the next invocation
            for run, _ in group:
                index.update(run.id, status="pending")
        raise
    finally:
        bar.close()
    if stop is None:  # a signal after the last run ended stops nothing
        return None
    left = sum(row["status"] == "pending" for row in index.rows(ids).values())
    return Stopped(stop, f"{checkpointed} running runs checkpointed, {left} of {len(ids)} runs left to run")


__all__ = ["group_runs", "run"]
