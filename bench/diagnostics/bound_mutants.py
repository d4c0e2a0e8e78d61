"""Mutation check of the bound's tests (issue #35): apply each mutant to a scratch copy, run the tests,
and report the first test that fails (a mutant no test kills is listed as SURVIVED).

    nice python bench/diagnostics/bound_mutants.py [--scratch /tmp/bound_mutants] [--only M1 M5 ...]

The first eight are the issue's surviving mutants, restated on the new code; the N* ones are mutants of
the new statistics, the R* ones of the training loop's monitor (``run.monitor_bound``) and its validation.
Each run: ``pytest -x`` on the tests that cover it (the analysis tests of the bound, not the slow MiniGrid
rollouts; for R*, tests/pvp_hitl/run/test_bound_monitor.py or test_validation.py), PYTHONPATH = the
scratch copy.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TESTS = ["tests/analysis/test_betting.py", "tests/analysis/test_bound.py",
         "tests/analysis/test_estimators.py", "tests/analysis/test_monitor.py",
         "tests/analysis/test_cli.py"]
RUN_TESTS = ["tests/pvp_hitl/run/test_bound_monitor.py"]  # the R mutants: the training loop's monitor
# name: (file, original, mutant, what it is[, the tests run on it: TESTS by default])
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
    "N3": ("analysis/kelly.py", "p = np.cumsum(u)[:-1] / np.arange(1, y.size)",
           "p = np.cumsum(u)[1:] / np.arange(2, y.size + 1)", "binary Kelly fraction peeks at the current step"),
    "N4": ("analysis/betting.py", "mix(*(np.cumsum(x, axis=1) for x in logs)).max(axis=1) >= threshold",
           "mix(*(np.cumsum(x, axis=1) for x in logs))[:, -1] >= threshold",
           "bounds not intersected over n"),
    "N5": ("analysis/conditional.py", 'return {"kappa_conditional": ((1 - i)[viol].astype(float), position[viol]),',
           'return {"kappa_conditional": (i[viol].astype(float), position[viol]),',
           "conditional miss indicator is the catch"),
    "N6": ("analysis/conditional.py", '"decided_at": None if at is None else int(episode[at - 1]) + 1,',
           '"decided_at": None if at is None else int(episode[at - 1]),', "decided episode off by one"),
    "N7": ("analysis/cli.py", "if args.strict and _v(rep.tight) == VIOLATED:",
           "if args.strict and VIOLATED in (_v(rep.tight), _v(rep.stated)):", "--strict fires on the stated verdict"),
    "N8": ("analysis/kelly.py", "CAP = 0.99 ", "CAP = 1.0 ", "the bets may risk all the wealth"),
    "N9": ("analysis/monitor.py", "self._step_episode[k] = np.r_[self._step_episode[k], self.episodes + position + 1]",
           "self._step_episode[k] = np.r_[self._step_episode[k], self.episodes + position]",
           "monitor's step-to-episode map off by one"),
    "N10": ("analysis/betting.py", "        f = np.r_[self.f[side], new]\n",
            "        f = np.r_[self.f[side], new]\n            f[start:] = np.r_[f[start + 1:], 1.0]\n",
            "generic Kelly fractions shifted: each uses the observation it bets on"),
    # session 9: the all-in bettor, the recorded horizon, cut episodes, the training loop's monitor
    "N11": ("analysis/betting.py", "WEIGHTS = (0.4, 0.4, 0.2)", "WEIGHTS = (0.8, 0.0, 0.2)",
            "the all-in bettor left out (the first version's two bettors)"),
    "N12": ("analysis/betting.py", "a = np.log1p(np.minimum(all_in, CAP / mm) * (u - mm))",
            "a = np.log1p(all_in * (u - mm))", "the all-in bet not capped at the largest safe bet away from theta0"),
    "N13": ("analysis/bound.py", 'info.get("max_episode_steps"), run=', "None, run=",
            "the time limit a run records is not the horizon"),
    "N14": ("analysis/steps.py", 'return steps[~steps["episode"].isin(cut)].reset_index(drop=True), cut',
            "return steps, cut", "an episode a stop cut mid-log is kept"),
    "R1": ("pvp_hitl/run/bound_monitor.py",
           'self.stop = self.stop or (self.mode == "stop" and not was and self.monitor.violated)',
           'self.stop = self.mode == "stop" and self.monitor.violated',
           "the monitor stops at every violated episode, not when the verdict becomes violated", RUN_TESTS),
    "R2": ("pvp_hitl/run/bound_monitor.py", "        if resume:\n            self._rebuild()",
           "        if False:\n            self._rebuild()", "resume does not rebuild the monitor", RUN_TESTS),
    "R3": ("pvp_hitl/run/bound_monitor.py", 'if bool(g["terminated"].iloc[-1]) or bool(g["truncated"].iloc[-1]):',
           "if True:", "the rebuilt monitor takes an episode a stop cut", RUN_TESTS),
    "R4": ("pvp_hitl/run/trainer.py", "stop = stop_requested() or stop_reason(self.bound_monitor)",
           "stop = stop_requested()", "the trainer ignores the monitor's stop", RUN_TESTS),
    "R5": ("pvp_hitl/run/trainer.py", "RunMonitor.of(cfg, self.task.max_episode_steps, self.out)",
           "RunMonitor.of(cfg, None, self.out)", "the monitor is not given the task's time limit", RUN_TESTS),
    "R6": ("pvp_hitl/validation.py", '    if cfg.run.monitor_bound == "off":\n        return\n    why',
           "    if True:\n        return\n    why", "a monitor with no bound to watch (no human, a person) accepted",
           ["tests/pvp_hitl/test_validation.py"]),
}


def run(name: str, scratch: Path) -> str:
    file, old, new, _, *tests = MUTANTS[name]
    path = scratch / file
    text = (ROOT / file).read_text()
    if text.count(old) != 1:
        return f"NOT APPLIED ({text.count(old)} matches)"
    path.write_text(text.replace(old, new))
    try:
        env = {**os.environ, "PYTHONPATH": str(scratch)}
        res = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider",
                              *(tests[0] if tests else TESTS)],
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
