"""Regenerate every figure and table: ``python -m paper_figures [--quick] [--out DIR] [NAME ...]``."""

from __future__ import annotations

import argparse
import importlib
import sys
import time
from pathlib import Path

from paper_figures import FIGURES


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m paper_figures", description=__doc__)
    p.add_argument("names", nargs="*", help=f"which to make (default all): {', '.join(FIGURES)}")
    p.add_argument("--out", default="paper_figures/out", help="output directory")
    p.add_argument("--quick", action="store_true", help="small budgets (minutes, not hours)")
    args = p.parse_args(argv)
    unknown = set(args.names) - set(FIGURES)
    if unknown:
        p.error(f"unknown figure(s) {', '.join(sorted(unknown))}; known: {', '.join(FIGURES)}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name in args.names or FIGURES:
        start = time.perf_counter()
        paths = importlib.import_module(FIGURES[name]).make(out, quick=args.quick)
        print(f"{name}: {', '.join(str(q) for q in paths)} ({time.perf_counter() - start:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
