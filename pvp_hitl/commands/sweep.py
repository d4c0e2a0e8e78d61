"""``pvp-hitl sweep`` and ``pvp-hitl report``: a grid of runs from a TOML spec, and its table over seeds."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from pvp_hitl.cli import fail, stopped_at_once


def sweep_main(argv: list[str]) -> int:
    """Run (or resume) a sweep spec into --out; exit 1 when a run failed."""
    from pvp_hitl.run.signals import Interrupted, Stopped
    from pvp_hitl.sweeps.driver import run, warn_mixed_precision
    from pvp_hitl.sweeps.index import STATUSES
    from pvp_hitl.sweeps.spec import expand

    p = argparse.ArgumentParser(prog="pvp-hitl sweep", description="Run a grid of runs from a TOML spec.")
    p.add_argument("spec", help="the sweep spec (TOML)")
    p.add_argument("--out", required=True, help="the sweep directory")
    p.add_argument("--backend", choices=["local", "ray"], default="local")
    p.add_argument("--workers", type=int, help="parallel runs (default: the CPUs)")
    p.add_argument("--address", help="a Ray cluster to join (host:port, ray://host:port, auto)")
    p.add_argument("--retry-failed", action="store_true", help="run failed runs again")
    p.add_argument("--batch", type=int, metavar="K", help="train up to K compatible runs (seeds, human parameters) "
                   "together in one process, their networks stacked (default: the spec's batch, else 1)")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--dry-run", action="store_true", help="list the runs and exit")
    args = p.parse_args(argv)
    try:
        if args.dry_run:
            runs = expand(args.spec)
            for r in runs:
                print(r.id)
            warn_mixed_precision(runs)
            return 0
        df = run(args.spec, args.out, backend=args.backend, workers=args.workers, address=args.address,
                 retry_failed=args.retry_failed, progress=not args.no_progress, batch=args.batch)
    except (ValueError, RuntimeError, OSError) as err:  # a spec, an --out that is a file or read-only, a full disk
        return fail("sweep", err)
    except Stopped as stop:
        print(f"pvp-hitl sweep: stopped by {stop.name}: {stop}; resume with: pvp-hitl sweep {shlex.join(argv)}",
              file=sys.stderr)
        return stop.exit_status
    except (KeyboardInterrupt, Interrupted) as err:
        return stopped_at_once("sweep", err, "its runs resume from their last checkpoints with: pvp-hitl sweep "
                                + shlex.join(argv))
    counts = df["status"].value_counts().to_dict()
    print(f"{len(df)} runs: " + ", ".join(f"{counts.get(s, 0)} {s}" for s in STATUSES) + f"; index {args.out}")
    for _, row in df[df["status"] == "failed"].iterrows():
        last = (row["error"] or "").strip().splitlines()
        print(f"  failed {row['id']}: {last[-1] if last else '?'}", file=sys.stderr)
    return 0 if counts.get("failed", 0) == 0 else 1


def report_main(argv: list[str]) -> int:
    """Aggregate a sweep over seeds into report.csv and report.md (and plots)."""
    from pvp_hitl.sweeps.report import report

    p = argparse.ArgumentParser(prog="pvp-hitl report", description="Aggregate a sweep over seeds.")
    p.add_argument("dir", help="the sweep directory (with index.sqlite)")
    p.add_argument("--plot", action="store_true", help="also draw the standard figures into DIR/plots/")
    p.add_argument("--allow-edited", action="store_true", help="include, with a warning, runs whose files differ "
                                                               "from what their summary.json sealed")
    p.add_argument("--tune", metavar="AXIS", help="also report_tuned.csv/.md: AXIS (e.g. learner.lr) chosen per "
                   "configuration of the other axes on validation, scored on test")
    args = p.parse_args(argv)
    try:
        table = report(args.dir, plot=args.plot, allow_edited=args.allow_edited, tune=args.tune)
    except (ValueError, OSError) as err:
        return fail("report", err)
    print((Path(args.dir) / "report.md").read_text())
    print(f"{len(table)} configurations; wrote {Path(args.dir) / 'report.csv'}")
    return 0
