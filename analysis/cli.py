"""Command-line entry points of the analysis (wired into the ``pvp-hitl`` console script elsewhere).

``pvp-hitl bound DIR [DIR ...]`` -> :func:`bound_main`: checks the bound on each run directory,
prints one table row per run and writes ``DIR/bound.json`` atomically.
"""

from __future__ import annotations

import argparse
import errno
import math
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, TextIO

from analysis.bound import BoundReport, check
from analysis.intervals import Estimate
from analysis.runs import load_run
from analysis.verdicts import VIOLATED, Verdict
from runlog.atomic import write_json

BOUND_JSON = "bound.json"


def write_json_atomic(path: str | os.PathLike[str], obj: Any) -> Path:
    """Write ``obj`` as strict JSON (no NaN) to ``path`` atomically (:mod:`runlog.atomic`)."""
    return write_json(path, obj, sort_keys=False, allow_nan=False)


def _one_line(exc: BaseException) -> str:
    """An error as one line; an OSError as its reason and its file."""
    if isinstance(exc, OSError) and exc.strerror:
        return f"{errno.errorcode.get(exc.errno or 0, 'OSError')}: {exc.strerror} ({exc.filename or '?'})"
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _fmt(x: float | None, width: int = 8) -> str:
    if x is None or not math.isfinite(x):
        return "-".rjust(width)
    return f"{x:{width}.4g}"


def _v(v: Verdict | None) -> str:
    return "-" if v is None else v.verdict


def _interval(e: Estimate | None) -> str:
    if e is None:
        return "-".center(19)
    return f"[{_fmt(e.low, 8)},{_fmt(e.high, 8)}]"


_HEADER = (
    f"{'run':<24} {'eps':>5} {'kap':>5} {'d':>3} {'ep':>5} {'H':>5} {'gamma':>6} "
    f"{'tight':>12} {'at':>5} {'margin':>8} {'margin interval':>19} {'attributed':>10} "
    f"{'kap_cond':>12} {'at':>5} {'eps_ctrl':>12} {'at':>5} "
    f"{'stated':>12} {'margin':>8} {'margin interval':>19} {'vacuous':>7} {'W(1-g)':>6} "
    f"{'kap_hat':>8} {'kap_eff':>8} {'eps_eff':>8} {'id_err':>8}"
)


def _at(v: Verdict | None) -> str:
    return f"{'-' if v is None or v.decided_at is None else v.decided_at:>5}"


def _row(name: str, rep: BoundReport) -> str:
    d, t, s, c = rep.discounted, rep.tight, rep.stated, rep.conditional or {}
    kc, ec = c.get("kappa_conditional"), c.get("epsilon_in_control")
    attributed = "-" if t is None or t.extra["attributed_to"] is None else t.extra["attributed_to"]
    vacuous = "-" if s is None else ("yes" if s.extra["vacuous"] else "no")
    id_err = max(rep.identities["S = W (kappa_hat + epsilon_hat psi)"].values())
    return (
        f"{name[:24]:<24} {_fmt(rep.epsilon, 5)} {_fmt(rep.kappa, 5)} "
        f"{'-' if rep.delay is None else rep.delay:>3} {rep.n_episodes:>5} "
        f"{'-' if rep.horizon is None else rep.horizon:>5} {rep.gamma:>6.3g} "
        f"{_v(t):>12} {_at(t)} {_fmt(None if t is None else t.margin.value)} "
        f"{_interval(None if t is None else t.margin)} {attributed:>10} "
        f"{_v(kc):>12} {_at(kc)} {_v(ec):>12} {_at(ec)} "
        f"{_v(s):>12} {_fmt(None if s is None else s.margin.value)} {_interval(None if s is None else s.margin)} "
        f"{vacuous:>7} {_fmt(d.W.value * (1 - rep.gamma), 6)} "
        f"{_fmt(d.kappa_hat.value)} {_fmt(d.kappa_eff.value)} {_fmt(d.epsilon_hat.value)} {_fmt(id_err)}"
    )


def _legend(confidence: float) -> str:
    a = 1.0 - confidence
    return (f"# verdicts: anytime-valid one-sided tests, a false verdict at most {a:.3g} per side at every episode "
            f"count; 'at' = episode decided at. margin intervals: each end a one-sided {confidence:.3g} bound "
            f"(two-sided {1 - 2 * a:.3g}). H = horizon of the range (- = none known). kap_hat/kap_eff/eps_eff: "
            "point estimates (bound.json has their two-sided bootstrap intervals)")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="pvp-hitl bound",
        description=(
            "Check PVP's intent-violation bound on run directories; print a table and write DIR/bound.json "
            "(every number and every verdict). Columns: tight = the verdict, the proof's first line "
            "E[sum_t gamma^t (C_t - kappa - eps*I_t)] <= 0 per episode, by an anytime-valid one-sided test at "
            "level 1 - confidence per side over the episodes: holds / violated / inconclusive; at = the episode "
            "it was decided at; margin = W(kappa + eps*psi) - S with its pair of one-sided --confidence bounds; "
            "attributed = kappa (joint misses, D.2), epsilon (errors in control, D.1) or joint. kap_cond = "
            "P(I=0 | Cn=1) <= kappa and eps_ctrl = P(Ch=1 | I=1) <= eps, tested per step (the simulated human's "
            "model). stated = the theorem's S <= (kappa + eps*psi)/(1-gamma), tested conservatively; W(1-g) is "
            "its slack factor, vacuous = the bound is at least the largest sum_t gamma^t an episode can reach. "
            "kap_hat = joint miss rate, kap_eff = P(I=0 | Cn=1), eps_eff = in-control error rate (profile noise "
            "included); id_err = the error of the identity S = W(kap_hat + eps_hat*psi), never a verdict."
        ),
    )
    p.add_argument("dirs", nargs="+", metavar="DIR", help="run directories")
    p.add_argument("--gamma", type=float, default=None, help="discount (default: [learner].gamma)")
    p.add_argument("--epsilon", type=float, default=None, help="human error rate (default: [human].epsilon)")
    p.add_argument("--kappa", type=float, default=None, help="human miss rate (default: [human].kappa)")
    p.add_argument("--horizon", type=int, default=None,
                   help="the time limit in steps, for the tests' range (default: the one the run records in "
                        "summary.json, else the length of the log's truncated episodes, else none: valid, less "
                        "powerful)")
    p.add_argument("--confidence", type=float, default=0.99,
                   help="c: each verdict's test is one-sided at 1 - c per side; each end of a margin interval "
                        "a one-sided c bound; the estimates' intervals two-sided c (default 0.99)")
    p.add_argument("--interval", choices=("bootstrap", "binomial"), default="bootstrap",
                   help="intervals of the estimates (no verdict uses them)")
    p.add_argument("--resamples", type=int, default=2000, help="bootstrap resamples (default 2000)")
    p.add_argument("--seed", type=int, default=0, help="bootstrap seed (default 0)")
    p.add_argument("--keep-incomplete", action="store_true", help="keep a last, incomplete episode")
    p.add_argument("--no-write", action="store_true", help="do not write DIR/bound.json")
    p.add_argument("--allow-edited", action="store_true",
                   help="check a run whose steps.csv, eval.csv or config.toml differ from what it recorded "
                        "(summary.json, or its checkpoint), with a warning, instead of refusing it")
    p.add_argument("--strict", action="store_true",
                   help="exit with status 1 when any run's tight verdict is 'violated'")
    return p


def bound_main(argv: list[str] | None = None, *, stdout: TextIO | None = None, stderr: TextIO | None = None,
               checkpoint_record: Callable[[Path], dict[str, Any] | None] | None = None) -> int:
    """``pvp-hitl bound DIR [DIR ...]``; returns the exit status.

    0 on success; 1 with ``--strict`` if any run's tight verdict is ``violated`` (a verdict, not an error);
    2 for bad arguments or values, or if some directory could not be checked or its ``bound.json`` not
    written (its error goes to stderr, one line; the other directories are still checked). Each run's files
    are verified first (:func:`analysis.runs.load_run`, a killed run's against ``checkpoint_record``); what
    is unverified is a warning line on stderr.
    """
    out = stdout or sys.stdout
    err = stderr or sys.stderr
    try:
        args = _parser().parse_args(argv)
    except SystemExit as exc:
        return int(exc.code) if isinstance(exc.code, int) else 2
    status = 0
    printed_header = False
    for d in args.dirs:
        try:
            run = load_run(d, allow_edited=args.allow_edited, checkpoint_record=checkpoint_record)
            for warning in run.warnings:
                print(f"pvp-hitl bound: warning: {warning}", file=err)
            rep = check(run, gamma=args.gamma, epsilon=args.epsilon, kappa=args.kappa,
                        confidence=args.confidence, interval=args.interval, n_resamples=args.resamples,
                        seed=args.seed, incomplete="keep" if args.keep_incomplete else "drop",
                        horizon=args.horizon)
        except (OSError, ValueError, TypeError) as exc:
            print(f"pvp-hitl bound: {d}: {_one_line(exc)}", file=err)
            status = 2  # bad input (a directory that holds no readable run): exit 2, as every command
            continue
        if not args.no_write:
            try:
                write_json_atomic(Path(d) / BOUND_JSON, rep.to_dict())
            except OSError as exc:  # a read-only run: its row is still printed
                print(f"pvp-hitl bound: {d}: cannot write {BOUND_JSON}: {_one_line(exc)} (--no-write checks a run "
                      "without writing it)", file=err)
                status = 2
        if not printed_header:
            print(_HEADER, file=out)
            printed_header = True
        print(_row(Path(d).resolve().name, rep), file=out)
        if args.strict and _v(rep.tight) == VIOLATED:
            status = status or 1
    if printed_header:
        print(_legend(args.confidence), file=out)
    return status


if __name__ == "__main__":  # pragma: no cover
    sys.exit(bound_main(sys.argv[1:]))
