"""``pvp-hitl reproduce RUN [RUN ...] --out DIR``: make a finished run again from its ``config.toml`` and say, file by
file, whether it came out bit for bit the same (docs/design.md, "Runs" and "Numerics across CPUs").

A finished run seals its ``summary.json`` with the digests of its logs and weights
(:func:`runlog.manifest.seal`), so the few small files a study commits of a run (``config.toml``,
``eval.csv``, ``summary.json``) are enough to check it, or to get its ``steps.csv`` back. ``reproduce``
trains RUN's config into DIR (or resumes DIR where an earlier ``reproduce`` was stopped, or only compares
where DIR already holds the finished run), then compares what DIR sealed with what RUN sealed:
``steps.csv`` and ``eval.csv`` (rows, SHA-256), ``weights.pt`` and ``best.pt`` (tensor digests). Where RUN
still has its ``steps.csv``, a log that differs is located (its first differing line). Exit status 0: every
file RUN sealed came out the same; 1: one differs; 2: an error (RUN not sealed or edited, DIR not empty).
Bit identity holds per CPU: the verdict names this CPU and the ones RUN recorded (``summary.json``'s
``cpus``; a run from before they were recorded names none). Several RUNs (a study's committed runs) are each
made again in ``DIR/<its name>``, one after the other, every RUN checked before any is made again.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from pvp_hitl.cli import fail, stopped_at_once

NOT_FINISHED = 1  # what a stopped reproduce returns beside the signal's own exit status (pvp_hitl.run.signals)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="pvp-hitl reproduce",
        description="Make a finished run again from its config.toml and compare it, file by file, with the "
                    "digests its summary.json sealed (steps.csv, eval.csv, weights.pt, best.pt). Exit 0: the "
                    "same bit for bit; 1: a file differs; 2: an error.")
    p.add_argument("run", metavar="RUN", nargs="+", help="a finished run directory (config.toml and a sealed "
                   "summary.json suffice: the files a study commits)")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="where to make it again: new or empty, or where a stopped reproduce of RUN left off; with "
                        "several RUNs, each goes to DIR/<its name>")
    return p


def original(run: Path) -> dict[str, Any]:
    """RUN's sealed summary, its config and whichever logs it still has checked against the seal (ValueError
    naming the file otherwise)."""
    from runlog.manifest import LOGS, is_sealed, read_summary, verify_logs

    summary = read_summary(run / "summary.json")
    if not is_sealed(summary):
        raise ValueError(f"{run / 'summary.json'}: " + ("missing" if summary is None else "not sealed (an earlier "
                         "version wrote it)") + ": there is nothing to compare a second run with")
    if not (run / "config.toml").is_file():
        raise ValueError(f"{run / 'config.toml'} is missing: the run cannot be made again without it")
    verify_logs(run, summary=summary, names=[n for n in LOGS if (run / n).is_file()])
    return summary


def make_again(run: Path, out: Path) -> tuple[dict[str, Any], str]:
    """The summary of RUN's config run in ``out`` and how it came: ``"made"`` (trained afresh), ``"resumed"``
    (from ``out``'s checkpoint) or ``"read"`` (``out`` already held the finished run, checked against its own
    seal: made by an earlier ``reproduce``, or copied there, which this cannot tell)."""
    if out.resolve() == run.resolve():
        raise ValueError(f"--out {out} is RUN itself: a run is made again into another directory")
    from pvp_hitl.config import RunConfig
    from pvp_hitl.run.signals import interrupted
    from pvp_hitl.run.trainer import resume, train
    from pvp_hitl.run.verify import verify_run
    from pvp_hitl.validation import validate_config

    cfg = validate_config(RunConfig.load(run / "config.toml"))
    if (out / "summary.json").is_file():
        summary, _ = verify_run(out, names=("config.toml", "steps.csv", "eval.csv"))
        if summary is not None and not interrupted(summary):
            if RunConfig.load(out / "config.toml") != cfg:
                raise ValueError(f"{out} holds a finished run of another config than {run / 'config.toml'}")
            return summary, "read"
    if (out / "checkpoint.pt").is_file():
        if RunConfig.load(out / "config.toml") != cfg:
            raise ValueError(f"{out} holds a run of another config than {run / 'config.toml'}: not resumed")
        return resume(out), "resumed"
    return train(cfg, out), "made"


def comparison_lines(run: Path, out: Path, first: dict[str, Any], again: dict[str, Any]) -> tuple[list[str], bool]:
    """A line per compared file and whether all came out the same."""
    from runlog.compare import compare_files, first_difference

    lines, same = [], True
    for name, equal, what in compare_files(first, again):
        where = ""
        if not equal and name.endswith(".csv") and (run / name).is_file() and (out / name).is_file():
            line = first_difference(run / name, out / name)
            where = f"; first differs at line {line}" if line is not None else ""
        lines.append(f"  {name:<11} {'same' if equal else 'DIFFERS'}: {what}{where}")
        same = same and equal
    return lines, same


def main(argv: list[str]) -> int:
    """``pvp-hitl reproduce RUN [RUN ...] --out DIR``: the comparison on stdout; exit 0 when every run came out
    the same, 1 when one differs, 2 on an error (every RUN is checked before any is made again)."""
    from pvp_hitl.run.signals import Interrupted, exit_status, interrupted
    from pvp_hitl.run.trainer import NonFiniteLoss
    from runlog.cpu import cpu_model
    from runlog.manifest import EditedRunError

    args = parser().parse_args(argv)
    runs = [Path(r) for r in args.run]
    outs = [Path(args.out)] if len(runs) == 1 else [Path(args.out) / r.resolve().name for r in runs]
    again_line = f"pvp-hitl reproduce {' '.join(args.run)} --out {args.out}"
    same_count = 0
    try:
        if len({o.name for o in outs}) < len(outs):
            raise ValueError("two RUNs share a directory name: each is made again in --out/<its name>")
        firsts = [original(run) for run in runs]
        for run, out, first in zip(runs, outs, firsts, strict=True):
            again, how = make_again(run, out)
            if interrupted(again):
                print(f"pvp-hitl reproduce: stopped by {again['stopped_by']} at step {again['total_steps']} of {run}; "
                      f"go on with: {again_line}")
                return exit_status(again["stopped_by"]) or NOT_FINISHED
            lines, same = comparison_lines(run, out, first, again)
            same_count += same
            recorded = ", ".join(first.get("cpus") or []) or "no CPU recorded"
            made = {"made": f"made again in {out}", "resumed": f"made again in {out} (resumed there)",
                    "read": f"compared with the finished run {out} already held (not made again now)"}[how]
            print(f"{run} {made}: {'reproduced bit for bit' if same else 'NOT reproduced'}", *lines,
                  f"  this CPU: {cpu_model()}; the run's: {recorded} (bit identity holds per CPU: docs/design.md, "
                  "\"Numerics across CPUs\")", sep="\n", flush=True)
    except (ValueError, EditedRunError, NonFiniteLoss, RuntimeError, OSError, MemoryError) as err:
        return fail("reproduce", err, args.out)
    except (KeyboardInterrupt, Interrupted) as err:
        return stopped_at_once("reproduce", err, f"go on with: {again_line}")
    if len(runs) > 1:
        print(f"{same_count} of {len(runs)} runs reproduced bit for bit")
    return 0 if same_count == len(runs) else 1


__all__ = ["comparison_lines", "main", "make_again", "original"]
