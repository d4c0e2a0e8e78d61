"""Mutation check of the bound's tests (issue #35): apply each mutant to a scratch copy, run the tests,
and report the first test that fails (a mutant no test kills is listed as SURVIVED).

    nice python bench/bound_mutants.py [--scratch /tmp/bound_mutants] [--only M1 M5 ...]

The first eight are the issue's surviving mutants, restated on the new code; the N* ones are mutants of
the new statistics. Each run: ``pytest -x`` on the analysis tests that cover the bound (not the slow
MiniGrid rollouts), PYTHONPATH = the scratch copy.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TESTS = ["tests/analysis/test_betting.py", "tests/analysis/test_analysis_bound.py",
         "tests/analysis/test_analysis_estimators.py", "tests/analysis/test_monitor.py",
         "tests/analysis/test_analysis_cli.py"]
# name: (file, original, mutant, what it is)
MUTANTS = {
    "M1": ("analysis/betting.py", "self.threshold = math.log(1.0 / self.alpha)",
           "self.threshold = math.log(2.0 / self.alpha)",
           "two-sided threshold (alpha/2 per side) in the one-sided test"),
    "M2": ("analysis/verdicts.py", "seq = sequence(x, lo=lo, hi=hi, theta0=0.0, alpha=1.0 - confidence)",
           "seq = sequence(x, lo=lo, hi=hi, theta0=0.0, alpha=(1.0 - confidence) / 2)",
           "the verdict's test at alpha/2"),
    "M3": ("analysis/estimators.py", "np.quantile(samples, [alpha / 2, 1 - alpha / 2])",
           "np.quantile(samples, [alpha, 1 - alpha])", "one-sided quantiles in the estimates' intervals"),
    "M4": ("analysis/estimators.py", "idx = rng.integers(0, n_episodes, size=(b, n_episodes))",
           "idx = rng.integers(0, max(n_episodes - 1, 1), size=(b, n_episodes))",
           "a bootstrap that never draws the last episode"),
    "M5": ("analysis/verdicts.py", "bound = (kappa + epsilon * psi) * g", "bound = (kappa + epsilon * psi**2) * g",
           "psi squared in the stated margin"),
    "M6": ("analysis/bound.py", "kappa: float | None = None, confidence: float = 0.99,",
           "kappa: float | None = None, confidence: float = 0.95,", "check()'s default confidence 0.95"),
    "M7": ("analysis/estimators.py", "return Estimate(value, float(min(low, value)), float(max(high, value)))",
           "return Estimate(value, float(low), float(max(high, value)))", "low end not widened to the point value"),
    "M8": ("analysis/estimators.py", "return Estimate(value, float(min(low, value)), float(max(high, value)))",
           "return Estimate(value, float(min(low, value)), float(high))", "high end not widened to the point value"),
    "N1": ("analysis/verdicts.py", '"tight": (-(kappa + epsilon) * weight, (1.0 - kappa) * weight),',
           '"tight": (-kappa * weight, (1.0 - kappa) * weight),', "the range of D forgets epsilon"),
    "N2": ("analysis/verdicts.py", "return (1.0 - gamma ** int(horizon)) / (1.0 - gamma)",
           "return (1.0 - gamma ** (int(horizon) + 1)) / (1.0 - gamma)", "G_H off by one step"),
    "N3": ("analysis/betting.py", "p = np.cumsum(u)[:-1] / np.arange(1, y.size)",
           "p = np.cumsum(u)[1:] / np.arange(2, y.size + 1)", "binary Kelly fraction peeks at the current step"),
    "N4": ("analysis/betting.py", "mix(np.cumsum(k, axis=1), np.cumsum(p, axis=1)).max(axis=1) >= threshold",
           "mix(np.cumsum(k, axis=1), np.cumsum(p, axis=1))[:, -1] >= threshold",
           "bounds not intersected over n"),
    "N5": ("analysis/conditional.py", 'return {"kappa_conditional": ((1 - i)[viol].astype(float), position[viol]),',
           'return {"kappa_conditional": (i[viol].astype(float), position[viol]),',
           "conditional miss indicator is the catch"),
    "N6": ("analysis/conditional.py", '"decided_at": None if at is None else int(episode[at - 1]) + 1,',
           '"decided_at": None if at is None else int(episode[at - 1]),', "decided episode off by one"),
    "N7": ("analysis/cli.py", "if args.strict and _v(rep.tight) == VIOLATED:",
           "if args.strict and VIOLATED in (_v(rep.tight), _v(rep.stated)):", "--strict fires on the stated verdict"),
    "N8": ("analysis/betting.py", "CAP = 0.99 ", "CAP = 1.0 ", "the bets may risk all the wealth"),
    "N9": ("analysis/monitor.py", "self._step_episode[k] = np.r_[self._step_episode[k], self.episodes + position + 1]",
           "self._step_episode[k] = np.r_[self._step_episode[k], self.episodes + position]",
           "monitor's step-to-episode map off by one"),
    "N10": ("analysis/betting.py", "        f = np.r_[self.f[side], new]\n",
            "        f = np.r_[self.f[side], new]\n            f[start:] = np.r_[f[start + 1:], 1.0]\n",
            "generic Kelly fractions shifted: each uses the observation it bets on"),
}


def run(name: str, scratch: Path) -> str:
    file, old, new, _ = MUTANTS[name]
    path = scratch / file
    text = (ROOT / file).read_text()
    if text.count(old) != 1:
        return f"NOT APPLIED ({text.count(old)} matches)"
    path.write_text(text.replace(old, new))
    try:
        env = {**os.environ, "PYTHONPATH": str(scratch)}
        res = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *TESTS],
                             cwd=scratch, env=env, capture_output=True, text=True)
        failed = re.findall(r"^FAILED (\S+)", res.stdout, flags=re.M)
        if res.returncode == 0:
            return "SURVIVED"
        return f"killed by {failed[0]}" if failed else f"killed (exit {res.returncode}): {res.stdout[-200:]!r}"
    finally:
        path.write_text(text)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--scratch", type=Path, default=Path("/tmp/bound_mutants"))
    p.add_argument("--only", nargs="*", default=None)
    args = p.parse_args(argv)
    if args.scratch.exists():
        shutil.rmtree(args.scratch)
    shutil.copytree(ROOT, args.scratch, ignore=shutil.ignore_patterns(".git", "__pycache__", "*.egg-info"))
    print("| mutant | what | result |\n|---|---|---|")
    for name in args.only or MUTANTS:
        print(f"| {name} | {MUTANTS[name][3]} | {run(name, args.scratch)} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
