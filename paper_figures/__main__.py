"""Regenerate the figures and tables: ``python -m paper_figures [--quick | --full] [--out DIR] [--workers N] NAME…``.

Without ``--quick`` or ``--full`` the budget is the ``standard`` tier, that of the committed results
(``paper_figures/results``). Each artefact's wall time, tier, commit and machine are appended to
``DIR/manifest.json``.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import platform
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

from paper_figures import FIGURES


def _record(out: Path, entry: dict) -> None:
    path = out / "manifest.json"
    manifest = json.loads(path.read_text()) if path.exists() else {}
    manifest[entry["name"]] = entry
    path.write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m paper_figures", description=__doc__)
    p.add_argument("names", nargs="*", help=f"which to make (default all): {', '.join(FIGURES)}")
    p.add_argument("--out", default="paper_figures/out", help="output directory")
    p.add_argument("--runs-dir", default=None, help="sweep directories (default ./paper_figures/runs/<tier>, "
                                                     "relative to the working directory)")
    p.add_argument("--workers", type=int, default=None, help="runs at once, in every tier (default: 2 in the quick "
                                                             "tier, 1 otherwise)")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--quick", action="store_true", help="tiny budgets (CI: all artefacts in minutes)")
    mode.add_argument("--full", action="store_true", help="the paper's budgets (hours to days)")
    args = p.parse_args(argv)
    unknown = set(args.names) - set(FIGURES)
    if unknown:
        p.error(f"unknown figure(s) {', '.join(sorted(unknown))}; known: {', '.join(FIGURES)}")
    from paper_figures._common import commit, set_workers, tier

    if args.workers is not None:
        try:
            set_workers(args.workers)
        except ValueError as err:
            p.error(str(err))

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    level = tier(args.quick, args.full)
    for name in args.names or FIGURES:
        start = time.perf_counter()
        paths = importlib.import_module(FIGURES[name]).make(out, quick=args.quick, full=args.full,
                                                             runs_dir=Path(args.runs_dir) if args.runs_dir else None)
        wall = time.perf_counter() - start
        _record(out, {"name": name, "tier": level, "wall_time_s": round(wall, 1), "commit": commit(),
                      "machine": f"{platform.node()} ({platform.machine()}, {os.cpu_count()} CPUs)",
                      "finished": datetime.now(UTC).isoformat(timespec="seconds"),
                      "files": sorted(str(Path(q).relative_to(out)) for q in paths)})
        print(f"{name}: {', '.join(str(q) for q in paths)} ({wall:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
