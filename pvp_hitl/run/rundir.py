"""A run directory: refusing someone else's files, one writer at a time, its saved configuration (docs/design.md,
"Runs").

A new run goes only into a missing or empty directory; a directory holding a run is continued with
``--resume``, and any other non-empty directory is refused (nothing of it is overwritten). While a
run writes, it holds an exclusive lock on ``DIR/.lock`` (``filelock``: an ``flock`` on Unix): a second
writer (another ``train --resume`` of the same directory, or a sweep worker) is refused with the holder's
pid. The temporary files of writes a kill cut short (:func:`runlog.atomic.leftover_temporaries`) count as
nothing and are removed by the next writer, once it holds the lock (:func:`open_run_directory`).
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from filelock import FileLock, Timeout

from pvp_hitl.config import RunConfig
from pvp_hitl.validation import validate_config
from runlog.atomic import leftover_temporaries, remove_leftover_temporaries

RUN_FILES = frozenset({"config.toml", "steps.csv", "eval.csv", "summary.json", "checkpoint.pt", "checkpoint.prev.pt",
                       "weights.pt", "best.pt", "bound.json", "tb", ".lock"})
LOCK = ".lock"
CHECKPOINTS = ("checkpoint.pt", "checkpoint.prev.pt", ".checkpoint.pt.new")  # what a resume can start from
LOGS = ("steps.csv", "eval.csv")


class NonFiniteLoss(RuntimeError):
    """A loss became NaN or infinite; the run stops and the last good checkpoint is kept."""


class RunDirError(ValueError):
    """A run directory that cannot be used (a file, someone else's files, another writer)."""


def check_directory(out: Path) -> None:
    """``out`` is a directory or can become one."""
    if out.exists() and not out.is_dir():
        raise RunDirError(f"--out {out} is a file, not a directory")
    for parent in out.parents:
        if parent.exists():
            if not parent.is_dir():
                raise RunDirError(f"--out {out}: {parent} is a file, not a directory")
            break


def directory_entries(out: Path) -> list[str]:
    """What ``out`` holds, sorted, but its lock and the temporary files of killed writes ([] if missing)."""
    if not out.is_dir():
        return []
    leftovers = {p.name for p in leftover_temporaries(out)}
    return sorted(p.name for p in out.iterdir() if p.name != LOCK and p.name not in leftovers)


def logged_rows(out: Path, headers: dict[str, str] | None = None) -> dict[str, int]:
    """The logs of ``out`` (steps.csv, eval.csv) that hold more than a run's header, with their lines after
    the first (plus one if the first is not a run's header: ``headers[name]`` where given, else any line
    starting ``step,``): what starting the run over would replace."""
    held = {}
    for name in LOGS:
        path = out / name
        if not path.is_file():
            continue
        with open(path, "rb") as f:
            first = f.readline().rstrip(b"\r\n").decode("utf-8", "replace")
            rows = sum(1 for line in f if line.strip())
        foreign = bool(first) and (first != headers[name] if headers and name in headers
                                   else not first.startswith("step,"))
        if rows or foreign:
            held[name] = rows + foreign
    return held


def check_fresh(out: Path) -> None:
    """Refuse to start a new run in ``out`` if it holds a run or anything else."""
    entries = directory_entries(out)
    if not entries:
        return
    if {"steps.csv", "checkpoint.pt", "checkpoint.prev.pt"} & set(entries):
        raise RunDirError(f"{out} already holds a run; use --resume {out} to continue it")
    raise RunDirError(f"{out} is not empty and holds no run of pvp-hitl's ({', '.join(entries[:5])}"
                      f"{', ...' if len(entries) > 5 else ''}); give a new or empty directory")


@contextmanager
def open_run_directory(out: Path, *, fresh: bool) -> Iterator[None]:
    """Check ``out`` (empty if ``fresh``), create it, hold its lock and remove what killed writes left."""
    check_directory(out)
    if fresh:
        check_fresh(out)
    out.mkdir(parents=True, exist_ok=True)
    with RunLock(out):
        remove_leftover_temporaries(out)
        yield


def kept_message(last_checkpoint: int | None, out: Path) -> str:
    """What is left to resume from, for an error that stopped a run."""
    if last_checkpoint is None:
        return f"no checkpoint was written yet in {out}"
    return f"the last good checkpoint ({last_checkpoint} steps) is kept in {out}"


class RunLock:
    """An exclusive lock on ``DIR/.lock`` for as long as the run writes ``DIR``; the file holds the writer's pid."""

    def __init__(self, out: Path) -> None:
        self.path = out / LOCK
        self._lock = FileLock(self.path, timeout=0)  # one try: a second writer is refused, not queued

    def acquire(self) -> None:
        try:
            self._lock.acquire()
        except Timeout:
            holder = (self.path.read_text().strip() if self.path.exists() else "") or "?"
            raise RunDirError(f"another process (pid {holder}) is writing the run in {self.path.parent}; "
                              "wait for it to finish or stop it first") from None
        self.path.write_text(str(os.getpid()))  # the lock is on the file, not its contents

    def release(self) -> None:
        if self._lock.is_locked:
            self._lock.release()

    def __enter__(self) -> RunLock:
        self.acquire()
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def saved_config(out: str | Path) -> RunConfig:
    """The configuration of the run in ``out`` (its ``config.toml``, checked); ValueError naming what is wrong."""
    out = Path(out)
    if not (out / "config.toml").exists():
        empty = out.is_dir() and not directory_entries(out)  # e.g. a kill before config.toml was in place
        raise ValueError(f"{out} holds no run to resume (no config.toml)" +
                         (f"; start it with pvp-hitl train ... --out {out}" if empty else ""))
    cfg = RunConfig.load(out / "config.toml", saved=True)
    try:
        validate_config(cfg)  # the run's own file: a registered task, every value's meaning
    except ValueError as err:
        raise ValueError(f"{out / 'config.toml'}: {err}") from None
    return cfg


def extended_config(cfg: RunConfig, steps: int | None, out: str | Path) -> RunConfig:
    """``cfg`` extended to ``steps`` in all (None: as it is); a run cannot be shortened, nor a human's fatigue,
    which ramps over the run's steps, be stretched."""
    if steps is None or steps == cfg.steps:
        return cfg
    if steps < cfg.steps:
        raise ValueError(f"--steps {steps} is below the run's {cfg.steps} steps; a run cannot be shortened")
    if cfg.human.kind == "simulated" and cfg.human.params().fatigued:
        raise ValueError(f"{Path(out) / 'config.toml'}: the human's fatigue (human.kappa_end, epsilon_end, delay_end) "
                         f"ramps over the run's {cfg.steps} steps; --steps {steps} would change the ramp")
    return dataclasses.replace(cfg, steps=steps)
