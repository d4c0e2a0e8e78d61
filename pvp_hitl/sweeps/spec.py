"""Sweeps: a grid of runs from a TOML spec, on a local process pool or a Ray cluster, resumable.

Spec (TOML file or the same structure as a dict)::

    [base]                  # a partial RunConfig, the tables of config.toml ("human.epsilon" = ... also works)
    task = "minigrid-empty"
    steps = 300
    [base.learner]
    gradient_steps = 2
    [axes]                  # any config key -> a non-empty list of values; the grid is their product
    "human.epsilon" = [0.0, 0.1]
    algo = ["pvp", "dqn"]
    seed = [0, 1]
    [[exclude]]             # drop every combination matching all the keys of one rule
    algo = "dqn"            # a list value matches any of its elements
    "human.epsilon" = 0.1

Every combination is validated with :meth:`RunConfig.from_dict` before anything runs. ``run.progress``
defaults to false in a sweep (the sweep has its own progress bar over runs).

Run ids: ``{algo}-{task}-{axis values}-s{seed}-{hash8}``, e.g. ``pvp-minigrid-empty-eps0.1-s0-1a2b3c4d``.
``hash8`` is the first 8 hex digits of the sha256 of the canonical JSON (sorted keys, no spaces) of
``RunConfig.to_dict()`` after ints given for float fields are made floats (``0`` and ``0.0`` are one
run). Learner fields left unset stay unset in the hash, so ``batch_size = 256`` given explicitly is a
different id from the DQN default. The run's directory is ``DIR/runs/<id>``, the layout of
``pvp-hitl train``; the same id in a later, larger sweep into the same DIR is reused, not re-run.
A default of ``RunConfig`` that changes between versions changes the ids of the runs that rely on it,
so an old spec then runs them again (a different configuration is a different run).

Index: ``DIR/index.sqlite`` (WAL; only the driver process writes). Table ``runs``: ``id`` (primary key),
``config`` (canonical JSON), ``axes`` (JSON of this run's axis values), ``status``
(pending/running/done/failed), ``attempts``, ``started_at``/``ended_at`` (ISO 8601 UTC), ``duration``
(s, of the last attempt), ``worker`` (host:pid), ``mode`` (trained/resumed/existing), ``error`` (the
traceback of the last failure), ``summary`` (summary.json as JSON). Table ``meta``: the last spec,
its axis keys and run ids (what ``pvp-hitl report`` aggregates).

Resuming: a run is done only when ``summary.json`` exists (train writes it atomically, last). On a new
invocation done runs are skipped; a run whose summary exists is marked done whatever the index says;
a pending/running one is resumed from its checkpoint (``pvp_hitl.run.trainer.resume``), or restarted when it
has none; a failed one is re-run from scratch only with ``retry_failed``. One driver per DIR at a time
(a lock file); a worker holds a per-run lock, so a worker orphaned by a killed driver finishes before
the same run is touched again. With Ray on a cluster, DIR must be on a file system every node sees.
"""

from __future__ import annotations

import argparse
import dataclasses
import fcntl
import hashlib
import itertools
import json
import re
import sys
import tomllib
from collections import deque
from pathlib import Path
from typing import Any

import pandas as pd
from tqdm import tqdm

from pvp_hitl.config import _NESTED, RunConfig, set_key
from pvp_hitl.sweeps.backends import STATUSES, Index, Run, _iso, make_backend

SPEC_KEYS = ("base", "axes", "exclude")
_ABBREV = {"human.epsilon": "eps", "human.kappa": "kappa", "human.delay": "delay", "human.release_after": "rel",
           "human.profile": "prof", "human.kind": "human", "learner.gradient_steps": "gs", "learner.lr": "lr"}
_FIXED_IN_ID = ("algo", "task", "seed")


class SpecError(ValueError):
    """A sweep spec is invalid (raised before any run starts)."""


# -- spec -----------------------------------------------------------------------------------------


def config_keys() -> dict[str, Any]:
    """Every dotted config key with its default (``learner.batch_size`` -> None, ...)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(RunConfig):
        if f.name in _NESTED:
            for sub in dataclasses.fields(_NESTED[f.name]):
                out[f"{f.name}.{sub.name}"] = getattr(_NESTED[f.name](), sub.name)
        else:
            out[f.name] = getattr(RunConfig(), f.name)
    return out


def _check_key(key: Any, where: str, *, tables: bool = True) -> None:
    known = config_keys()
    if not isinstance(key, str) or (key not in known and not (tables and key in _NESTED)):
        raise SpecError(f"{where}: unknown config key {key!r}; known keys: {', '.join(known)}")


def _is_float_field(f: dataclasses.Field) -> bool:
    """A float field, also one defaulting to None (``lr: float | None``)."""
    kinds = {t.strip() for t in str(f.type).split("|")}
    return isinstance(f.default, float) or ("float" in kinds and "int" not in kinds)


def _floats(obj: Any, cls: type = RunConfig) -> Any:
    """``obj`` with ints in float fields made floats (so that 0 and 0.0 are the same run)."""
    for f in dataclasses.fields(cls):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            _floats(value, type(value))
        elif _is_float_field(f) and isinstance(value, int) and not isinstance(value, bool):
            setattr(obj, f.name, float(value))
    return obj


def _build(data: dict[str, Any], where: str) -> RunConfig:
    try:
        return _floats(RunConfig.from_dict(data))
    except (ValueError, TypeError) as err:
        raise SpecError(f"{where}: {err}") from None


def _merge(base: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``overrides`` (dotted keys or nested tables) merged in, key by key."""
    data = json.loads(json.dumps(base))  # deep copy
    for key, value in overrides.items():
        if isinstance(value, dict):
            for sub, v in value.items():
                set_key(data, f"{key}.{sub}", v)
        else:
            set_key(data, key, value)
    return data


def load_spec(spec: str | Path | dict[str, Any]) -> dict[str, Any]:
    """Read a spec (a TOML path or a dict) and check its shape."""
    if isinstance(spec, str | Path):
        path = Path(spec)
        try:
            spec = tomllib.loads(path.read_text())
        except (OSError, tomllib.TOMLDecodeError) as err:
            raise SpecError(f"cannot read sweep spec {path}: {err}") from None
    if not isinstance(spec, dict):
        raise SpecError(f"a sweep spec is a table with {', '.join(SPEC_KEYS)}, got {type(spec).__name__}")
    unknown = set(spec) - set(SPEC_KEYS)
    if unknown:
        raise SpecError(f"unknown sweep spec key(s): {', '.join(sorted(unknown))}; known: {', '.join(SPEC_KEYS)}")
    base, axes, exclude = spec.get("base", {}), spec.get("axes", {}), spec.get("exclude", [])
    if not isinstance(base, dict) or not isinstance(axes, dict):
        raise SpecError("[base] and [axes] must be tables")
    if isinstance(exclude, dict):
        exclude = [exclude]
    if not isinstance(exclude, list) or not all(isinstance(rule, dict) and rule for rule in exclude):
        raise SpecError("exclude must be a list of non-empty tables ([[exclude]])")
    return {"base": base, "axes": axes, "exclude": exclude}


def _matches(rule: dict[str, Any], flat: dict[str, Any]) -> bool:
    for key, want in rule.items():
        have = flat[key]
        if isinstance(want, list) and not isinstance(have, list):
            if have not in want:
                return False
        elif have != want:
            return False
    return True


def _flat(cfg: RunConfig) -> dict[str, Any]:
    return {key: (getattr(getattr(cfg, key.split(".")[0]), key.split(".")[1]) if "." in key else getattr(cfg, key))
            for key in config_keys()}


def _fmt(value: Any) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return format(value, "g")
    if isinstance(value, list | tuple):
        return "x".join(_fmt(v) for v in value)
    return str(value)


def run_id(config: dict[str, Any], axes: dict[str, Any]) -> str:
    """``{algo}-{task}-{axis values}-s{seed}-{hash8}`` (see the module docstring)."""
    canonical = json.dumps(config, sort_keys=True, separators=(",", ":"))
    digest = hashlib.sha256(canonical.encode()).hexdigest()[:8]
    parts = [str(config["algo"]), str(config["task"])]
    parts += [_ABBREV.get(k, k.rsplit(".", 1)[-1]) + _fmt(v) for k, v in axes.items() if k not in _FIXED_IN_ID]
    readable = re.sub(r"[^A-Za-z0-9.+_-]", "_", "-".join(parts))[:100]
    return f"{readable}-s{config['seed']}-{digest}"


def expand(spec: str | Path | dict[str, Any]) -> list[Run]:
    """Every run of the spec, validated, in grid order (the last axis varies fastest)."""
    spec = load_spec(spec)
    base = _merge({"run": {"progress": False}}, spec["base"])
    _build(base, "[base]")
    axes = spec["axes"]
    for key, values in axes.items():
        _check_key(key, "[axes]")
        if not isinstance(values, list):
            raise SpecError(f"[axes] {key}: give a list of values, got {values!r}")
        if not values:
            raise SpecError(f"[axes] {key} is empty: give at least one value")
        for value in values:
            _build(_merge(base, {key: value}), f"[axes] {key} = {value!r}")
    for rule in spec["exclude"]:
        for key in rule:
            _check_key(key, "[[exclude]]", tables=False)
    runs: dict[str, Run] = {}
    for combo in itertools.product(*axes.values()):
        values = dict(zip(axes, combo, strict=True))
        cfg = _build(_merge(base, values), f"combination {values}")
        if any(_matches(rule, _flat(cfg)) for rule in spec["exclude"]):
            continue
        config = cfg.to_dict()
        run = Run(run_id(config, values), config, values)
        if run.id in runs:
            if runs[run.id].config != config:
                raise SpecError(f"two configurations share the id {run.id}; change the sweep")
            raise SpecError(f"the combinations {runs[run.id].axes} and {values} give the same run; "
                            "remove the duplicate axis value")
        runs[run.id] = run
    if not runs:
        raise SpecError("the sweep has no runs: every combination is excluded")
    return list(runs.values())


# -- driver ---------------------------------------------------------------------------------------


def _lock(out: Path) -> Any:
    f = open(out / ".sweep.lock", "w")  # noqa: SIM115 - held for the driver's lifetime
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        f.close()
        raise RuntimeError(f"another sweep driver is running on {out}") from None
    return f


def _reconcile(index: Index, runs: list[Run], out: Path, retry_failed: bool) -> list[tuple[Run, bool]]:
    """The runs to execute, each with ``fresh`` (start from scratch); records runs found finished."""
    rows = index.rows()
    todo = []
    for run in runs:
        status, summary_path = rows[run.id]["status"], out / "runs" / run.id / "summary.json"
        summary = None
        if summary_path.exists():
            try:
                summary = json.loads(summary_path.read_text())
            except (OSError, ValueError):
                summary = None
        if summary is not None:
            if status != "done":  # finished, but the driver died before recording it
                index.update(run.id, status="done", summary=json.dumps(summary), error=None,
                             ended_at=_iso(summary_path.stat().st_mtime))
            continue
        if status == "failed" and not retry_failed:
            continue
        fresh = status == "failed" or summary_path.exists()  # retried, or a corrupt summary
        index.update(run.id, status="pending")
        todo.append((run, fresh))
    return todo


def run(spec: str | Path | dict[str, Any], out: str | Path, backend: str = "local", workers: int | None = None,
        address: str | None = None, retry_failed: bool = False, progress: bool = True) -> pd.DataFrame:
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
    """
    raw = load_spec(spec)
    runs = expand(raw)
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
                _execute(index, be, todo, out, [r.id for r in runs], progress)
                aborted = False
                return index.frame([r.id for r in runs])
            finally:
                index.close()
        finally:
            lock.close()
    finally:
        be.shutdown(abort=aborted)


def _execute(index: Index, be: Any, todo: list[tuple[Run, bool]], out: Path, ids: list[str], progress: bool) -> None:
    counts = dict.fromkeys(STATUSES, 0)
    for row in index.rows(ids).values():
        counts[row["status"]] += 1
    finished_before = counts["done"] + counts["failed"]
    pending, inflight, crashes = deque(todo), {}, set()
    bar = tqdm(total=len(ids), initial=finished_before, unit="run", disable=not progress, dynamic_ncols=True,
               desc="sweep", file=sys.stderr)
    try:
        while pending or inflight:
            while pending and len(inflight) < be.workers:
                run, fresh = pending.popleft()
                index.start(run.id)
                task = {"id": run.id, "config": run.config, "dir": str(out / "runs" / run.id),
                        "lock": str(out / "locks" / f"{run.id}.lock"), "fresh": fresh}
                inflight[be.submit(task)] = (run, fresh)
            for handle in be.wait(list(inflight), timeout=0.5):
                run, fresh = inflight.pop(handle)
                res = be.result(handle, run.id)
                if res.get("crashed") and run.id not in crashes:  # the worker process died: try once more
                    crashes.add(run.id)
                    pending.appendleft((run, fresh))
                    continue
                index.update(run.id, status=res["status"], started_at=_iso(res.get("started_at")),
                             ended_at=_iso(res["ended_at"]), duration=res.get("duration"), worker=res.get("worker"),
                             mode=res.get("mode"), error=res.get("error"),
                             summary=json.dumps(res["summary"]) if res.get("summary") is not None else None)
                counts[res["status"]] += 1
                bar.update(1)
            bar.set_postfix(done=counts["done"], failed=counts["failed"], running=len(inflight), refresh=False)
            bar.refresh()
    except BaseException:
        for run, _ in inflight.values():  # interrupted: these will be resumed by the next invocation
            index.update(run.id, status="pending")
        raise
    finally:
        bar.close()


# -- CLI ------------------------------------------------------------------------------------------


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="pvp-hitl sweep", description="Run a grid of runs from a TOML spec.")
    p.add_argument("spec", help="the sweep spec (TOML)")
    p.add_argument("--out", required=True, help="the sweep directory")
    p.add_argument("--backend", choices=["local", "ray"], default="local")
    p.add_argument("--workers", type=int, help="parallel runs (default: the CPUs)")
    p.add_argument("--address", help="a Ray cluster to join (host:port, ray://host:port, auto)")
    p.add_argument("--retry-failed", action="store_true", help="run failed runs again")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--dry-run", action="store_true", help="list the runs and exit")
    args = p.parse_args(argv)
    try:
        if args.dry_run:
            for r in expand(args.spec):
                print(r.id)
            return 0
        df = run(args.spec, args.out, backend=args.backend, workers=args.workers, address=args.address,
                 retry_failed=args.retry_failed, progress=not args.no_progress)
    except (ValueError, RuntimeError) as err:
        print(f"pvp-hitl sweep: error: {err}", file=sys.stderr)
        return 2
    counts = df["status"].value_counts().to_dict()
    print(f"{len(df)} runs: " + ", ".join(f"{counts.get(s, 0)} {s}" for s in STATUSES) + f"; index {args.out}")
    for _, row in df[df["status"] == "failed"].iterrows():
        last = (row["error"] or "").strip().splitlines()
        print(f"  failed {row['id']}: {last[-1] if last else '?'}", file=sys.stderr)
    return 0 if counts.get("failed", 0) == 0 else 1


__all__ = ["Index", "Run", "SpecError", "config_keys", "expand", "load_spec", "main", "run", "run_id"]
