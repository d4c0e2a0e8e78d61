"""``provenance.json``: how a benchmark or experiment run was made (issue 32), beside its own files.

A bench script writes it into each run directory it makes, once the run has finished (a new run needs an
empty directory, so it is never written before). The keys:

* ``label`` -- what the figures call the run's group (``"pvp bench 30K"``);
* ``command`` -- the command line that made it, as run from the repository's root;
* ``commit`` -- the code it ran: the short hash, ``+dirty`` when the tree differed;
* ``human`` -- the ``[human]`` table of its ``config.toml``;
* ``teacher`` -- whom the simulated human follows (MetaDrive's ``teacher`` option, or the task's expert);

and any more the script adds: ``experiment`` (which benchmark), ``date`` (when the run was recorded: ISO
8601), ``note``, ``commit_source`` (``"recorded"`` when the commit was noted as the run was made, else how it
was found). ``paper_figures.bench_runs`` finds the committed runs of the figures by their provenance files.
"""

from __future__ import annotations

import json
import subprocess
import tomllib
from pathlib import Path
from typing import Any

from runlog.atomic import write_text

FILE = "provenance.json"
REQUIRED = ("label", "command", "commit", "human", "teacher")


def git_commit(root: str | Path) -> str:
    """The short HEAD commit of the repository at ``root``, ``+dirty`` when its tracked files differ;
    ``unknown`` outside git."""
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True,
                              check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + ("+dirty" if dirty else "")


def human_text(human: dict[str, Any]) -> str:
    """``", keyboard, release after 5"``: a ``[human]`` table's device profile and release rule where they
    are not the defaults (none, 1), for a label."""
    parts = [human["profile"]] if human.get("profile") else []
    if human.get("release_after", 1) != 1:
        parts.append(f"release after {human['release_after']}")
    return "".join(f", {p}" for p in parts)


def write_provenance(run_dir: str | Path, *, label: str, command: str, commit: str, teacher: str,
                     human: dict[str, Any] | None = None, **extra: Any) -> Path:
    """Write ``run_dir/provenance.json`` (atomically); ``human`` defaults to the run's ``config.toml``
    ``[human]`` table. Returns its path."""
    run_dir = Path(run_dir)
    if human is None:
        human = tomllib.loads((run_dir / "config.toml").read_text()).get("human", {})
    record = {"label": label, "command": command, "commit": commit, "human": human, "teacher": teacher, **extra}
    return write_text(run_dir / FILE, json.dumps(record, indent=1, sort_keys=True) + "\n")


def read_provenance(run_dir: str | Path) -> dict[str, Any]:
    """The provenance of ``run_dir``; ValueError naming the file when it lacks a key of :data:`REQUIRED`."""
    path = Path(run_dir) / FILE
    record = json.loads(path.read_text())
    missing = [k for k in REQUIRED if k not in record]
    if missing:
        raise ValueError(f"{path}: no {', '.join(missing)} (a provenance file holds {', '.join(REQUIRED)})")
    return record


__all__ = ["FILE", "REQUIRED", "git_commit", "human_text", "read_provenance", "write_provenance"]
