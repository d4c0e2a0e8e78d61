"""Command-line entry points of the analysis (wired into the ``pvp-hitl`` console script elsewhere).

``pvp-hitl bound DIR [DIR ...]`` -> :func:`bound_main`: checks the bound on each run directory,
prints one table row per run and writes ``DIR/bound.json`` atomically.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path
from typing import Any, TextIO

from analysis.bound import BoundReport, check
from runlog.atomic import write_json

BOUND_JSON = "bound.json"


def write_json_atomic(path: str | os.PathLike[str], obj: Any) -> Path:
    """Write ``obj`` as strict JSON (no NaN) to ``path`` atomically (:mod:`runlog.atomic`)."""
    return write_json(path, obj, sort_keys=False, allow_nan=False)


def _fmt(x: float | None, width: int = 8) -> str:
    if x is None or not math.isfinite(x):
        return "-".rjust(width)
    return f"{x:{width}.4g}"


def _verdict(v: bool | None) -> str:
    return {True: "yes", False: "NO", None: "-"}[v]


_HEADER = (
    f"{'run':<24} {'eps':>5} {'kap':>5} {'d':>3} {'ep':>5} {'gamma':>6} "
    f"{'S':>8} {'S_low':>8} {'psi':>8} {'kap_hat':>8} {'eps_hat':>8} {'kap_eff':>8} "
    f"{'B_meas':>8} {'B_par':>8} {'B_par_hi':>8} {'holds':>5} {'B_eff':>8} {'eff':>4} "
    f"{'B_unif':>8} {'unif':>4}"
)


def _row(name: str, rep: BoundReport) -> str:
    d, u = rep.discounted, rep.uniform
    return (
        f"{name[:24]:<24} {_fmt(rep.epsilon, 5)} {_fmt(rep.kappa, 5)} "
        f"{'-' if rep.delay is None else rep.delay:>3} {rep.n_episodes:>5} {rep.gamma:>6.3g} "
        f"{_fmt(d.S.value)} {_fmt(d.S.low)} {_fmt(d.psi.value)} {_fmt(d.kappa_hat.value)} "
        f"{_fmt(d.epsilon_hat.value)} {_fmt(d.kappa_eff.value)} {_fmt(d.bound_measured.value)} "
        f"{_fmt(d.bound_params.value)} {_fmt(d.bound_params.high)} {_verdict(d.holds_params):>5} "
        f"{_fmt(d.bound_eff.value)} {_verdict(d.holds_eff):>4} "
        f"{_fmt(u.bound_measured.value)} {_verdict(u.holds_measured):>4}"
    )


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="pvp-hitl bound",
        description=(
            "Check PVP's intent-violation bound S <= (kappa + eps*psi)/(1-gamma) on run directories; "
            "print a table and write DIR/bound.json. Columns: S, S_low = discounted S and its lower "
            "interval end; B_meas = (kappa_hat + eps_hat*psi)/(1-gamma); B_par = the bound from the "
            "human's kappa, epsilon (holds: S_low <= B_par_hi); B_eff = the same with the effective "
            "miss rate; B_unif / unif = the measured bound with uniform-weight rates, and whether S "
            "stays below it."
        ),
    )
    p.add_argument("dirs", nargs="+", metavar="DIR", help="run directories")
    p.add_argument("--gamma", type=float, default=None, help="discount (default: [learner].gamma)")
    p.add_argument("--epsilon", type=float, default=None, help="human error rate (default: [human].epsilon)")
    p.add_argument("--kappa", type=float, default=None, help="human miss rate (default: [human].kappa)")
    p.add_argument("--confidence", type=float, default=0.99, help="interval level (default 0.99)")
    p.add_argument("--interval", choices=("bootstrap", "binomial"), default="bootstrap")
    p.add_argument("--resamples", type=int, default=2000, help="bootstrap resamples (default 2000)")
    p.add_argument("--seed", type=int, default=0, help="bootstrap seed (default 0)")
    p.add_argument("--keep-incomplete", action="store_true", help="keep a last, incomplete episode")
    p.add_argument("--no-write", action="store_true", help="do not write DIR/bound.json")
    p.add_argument("--strict", action="store_true",
                   help="exit with status 1 if the discounted params bound fails on some run")
    return p


def bound_main(argv: list[str] | None = None, *, stdout: TextIO | None = None,
               stderr: TextIO | None = None) -> int:
    """``pvp-hitl bound DIR [DIR ...]``; returns the exit status.

    0 on success; 1 if some directory could not be checked (its error goes to stderr; the other
    directories are still checked), or with ``--strict`` if a discounted ``holds_params`` is False;
    2 for bad arguments.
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
            rep = check(d, gamma=args.gamma, epsilon=args.epsilon, kappa=args.kappa,
                        confidence=args.confidence, interval=args.interval, n_resamples=args.resamples,
                        seed=args.seed, incomplete="keep" if args.keep_incomplete else "drop")
        except (FileNotFoundError, ValueError, TypeError) as exc:
            print(f"pvp-hitl bound: {d}: {exc}", file=err)
            status = 1
            continue
        if not args.no_write:
            write_json_atomic(Path(d) / BOUND_JSON, rep.to_dict())
        if not printed_header:
            print(_HEADER, file=out)
            printed_header = True
        print(_row(Path(d).resolve().name, rep), file=out)
        if args.strict and rep.discounted.holds_params is False:
            status = status or 1
    return status


if __name__ == "__main__":  # pragma: no cover
    sys.exit(bound_main(sys.argv[1:]))
