"""The CPU time of this process and its descendants: what a run costs, its simulator and evaluation workers included.

``time.process_time()`` counts this process only, but a MetaDrive run steps its simulator in a child
process (``pvp_hitl/tasks/metadrive/sim.py``) and an evaluation pool runs in worker processes: their CPU is
part of the run's cost. :func:`tree_cpu_time` adds to this process's CPU time that of every live descendant
(Linux: ``/proc/<pid>/task/<tid>/children`` and ``/proc/<pid>/stat``) and that of the children it has already
reaped (``os.times()``: a reaped child's CPU, with its own reaped descendants', moves there when it is waited
for, so a child is counted once, alive or gone). Where ``/proc`` has no children lists (not Linux, or a kernel
without them) only the reaped children are added; :func:`measures_live_children` says which.
"""

from __future__ import annotations

import functools
import os
import platform
import time
from pathlib import Path

CPU_SCOPE = "process tree"  # summary.json's cpu_scope for a run that counted its descendants ("process": it did not)
_PROC = Path("/proc")
_TICKS = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100


@functools.cache
def cpu_model() -> str:
    """This CPU's model name and, on x86-64, its family and model numbers (``"AMD EPYC 9R14 (family 25 model 17)"``),
    from ``/proc/cpuinfo``; ``platform.processor()`` (or ``"unknown"``) where that cannot be read. What a timing
    or a bit-identity claim names beside itself (docs/design.md, "Numerics across CPUs")."""
    try:
        lines = (_PROC / "cpuinfo").read_text().splitlines()
    except OSError:
        return platform.processor() or "unknown"
    first: dict[str, str] = {}
    for line in lines:
        key, sep, value = line.partition(":")
        if not sep:
            if first:
                break  # the first processor's block is enough
            continue
        first.setdefault(key.strip(), value.strip())
    name = first.get("model name") or platform.processor() or "unknown"
    if "cpu family" in first and "model" in first:
        name += f" (family {first['cpu family']} model {first['model']})"
    return name


def _children(pid: int) -> list[int]:
    out: list[int] = []
    try:
        tasks = list((_PROC / str(pid) / "task").iterdir())
    except OSError:
        return out
    for task in tasks:
        try:
            out += [int(p) for p in (task / "children").read_text().split()]
        except (OSError, ValueError):
            continue
    return out


def _own_cpu(pid: int) -> float:
    """utime + stime of a live process and cutime + cstime of the children it reaped, in seconds (0 for one that
    has gone)."""
    try:
        stat = (_PROC / str(pid) / "stat").read_text()
    except OSError:
        return 0.0
    fields = stat[stat.rindex(")") + 2:].split()  # after "pid (comm) ": field 3 onwards; comm may hold spaces
    return sum(map(int, fields[11:15])) / _TICKS  # utime, stime, cutime, cstime: fields 14-17 of proc(5)


def live_descendants(pid: int | None = None) -> list[int]:
    """The pids of every live descendant of ``pid`` (default this process), depth first."""
    todo, seen = _children(os.getpid() if pid is None else pid), []
    while todo:
        child = todo.pop()
        if child not in seen:
            seen.append(child)
            todo += _children(child)
    return seen


def measures_live_children() -> bool:
    """Whether this system lists a process's children in ``/proc`` (else only reaped children are counted)."""
    return (_PROC / str(os.getpid()) / "task" / str(os.getpid()) / "children").exists()


def tree_cpu_time() -> float:
    """CPU seconds of this process, its live descendants and its reaped children, so far (monotone while the
    tree only grows and reaps; take differences, as :func:`time.process_time`'s)."""
    t = os.times()
    return time.process_time() + t.children_user + t.children_system + sum(map(_own_cpu, live_descendants()))
