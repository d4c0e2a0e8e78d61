"""Calibration of the bound's verdicts (issue #35): false alarms, coverage and power by episode count.

Fixed-novice rollouts of the simulated human on MiniGrid two-room (time limit H = 40 steps), gamma = 0.99,
confidence 0.99 (alpha = 0.01 per side). Each log has 50 complete episodes; the verdict at N episodes is the
check on its first N. Honest humans sit on the boundary of the hypothesis they are checked against
(kappa = 0 at delay 0 for the joint form: E[D] = 0 exactly; delay 0 for the conditional rates: each draw
is kappa, epsilon exactly), so a "violated" there is a false alarm and the margin's true value is 0;
dishonest claims give the power. "monitor" = looking after every episode up to N and stopping at the first
"violated" (optional stopping); for the old bootstrap verdict the looks are at N in (2, 3, 5, 10, 20, 50)
only (fewer looks than the monitor, so its rate is a lower bound). Rates come with their Clopper-Pearson 95 %
interval over the repetitions.

    nice python bench/diagnostics/bound_calibration.py --cache /tmp/bound_cache    # rollouts (cached) + new code
    PYTHONPATH=<old checkout> nice python bench/diagnostics/bound_calibration.py --cache /tmp/bound_cache --method old

The first writes the logs to --cache (pickles); ``--method old`` reads them and measures the verdict of
``analysis.bound.check`` of whatever checkout is on PYTHONPATH (the bootstrap of the starting commit).
Prints markdown tables and writes bench/results/bound_calibration-<method>.json.
"""

from __future__ import annotations

import argparse
import json
import pickle
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

ROOT = Path(__file__).resolve().parents[2]
TASK, GAMMA, HORIZON, CONFIDENCE = "minigrid-tworoom", 0.99, 40, 0.99
NS = (2, 3, 5, 10, 20, 50)
N_MAX = NS[-1]
# name: (true human, claimed kappa, claimed epsilon, P(novice plays the expert's action), honest)
SETTINGS = {
    "B1 kappa 0, eps 0.1": ({"kappa": 0.0, "epsilon": 0.1}, 0.0, 0.1, 0.0, True),
    "B2 kappa 0, eps 0.3": ({"kappa": 0.0, "epsilon": 0.3}, 0.0, 0.3, 0.0, True),
    "B3 kappa 0, eps 0.7 (left-skewed D)": ({"kappa": 0.0, "epsilon": 0.7}, 0.0, 0.7, 0.0, True),
    "B4 kappa 0.3, eps 0.1": ({"kappa": 0.3, "epsilon": 0.1}, 0.3, 0.1, 0.0, True),
    "B5 kappa 0.9, eps 0, 70%-expert novice": ({"kappa": 0.9, "epsilon": 0.0}, 0.9, 0.0, 0.7, True),
    "P1 kappa 0.9 claimed 0.3, random novice": ({"kappa": 0.9, "epsilon": 0.0}, 0.3, 0.0, 0.0, False),
    "P2 kappa 0.9 claimed 0.3, 70%-expert novice": ({"kappa": 0.9, "epsilon": 0.0}, 0.3, 0.0, 0.7, False),
    "P3 delay 2 at kappa 0, eps 0.1": ({"kappa": 0.0, "epsilon": 0.1, "delay": 2}, 0.0, 0.1, 0.0, False),
    "P4 eps 0.3 claimed 0.05, kappa 0": ({"kappa": 0.0, "epsilon": 0.3}, 0.0, 0.05, 0.0, False),
}
REFERENCE = ("B4 kappa 0.3, eps 0.1", "P3 delay 2 at kappa 0, eps 0.1")  # margins that are not 0: MC truth
# the honest settings exactly on each test's boundary (mean = the tested value): there "holds" is an error too
BOUNDARY = {"tight": ("B1", "B2", "B3"), "kappa_conditional": ("B4", "B5"),
            "epsilon_in_control": ("B1", "B2", "B3", "B4")}


def rollout(human: dict, p_expert: float, n_episodes: int, seed: int) -> pd.DataFrame:
    """``n_episodes`` complete episodes of a novice that plays the expert's action with probability
    ``p_expert`` and a uniformly random one otherwise, with the simulated human ``human``."""
    from pvp_hitl.envs.novice_env import make_novice_env
    from runlog.steplog import columns, record_to_row

    env = make_novice_env(TASK, {"delay": 0, **human}, seed=seed)
    rng = np.random.default_rng(seed + 1)
    n_actions = int(env.action_space.n)
    rows, episode, step = [], 0, 0
    env.reset(seed=seed)
    while episode < n_episodes:
        action = env.task.expert(env.state) if rng.random() < p_expert else int(rng.integers(n_actions))
        _, _, terminated, truncated, record = env.step(action)
        rows.append(record_to_row(record, step=step, episode=episode, action_dim=None))
        step += 1
        if terminated or truncated:
            episode += 1
            env.reset()
    env.close()
    return pd.DataFrame(rows, columns=columns(None))


def make_logs(cache: Path, reps_honest: int, reps_power: int, reference: int) -> dict:
    path = cache / f"logs-{reps_honest}-{reps_power}-{reference}.pkl"
    if path.exists():
        return pickle.loads(path.read_bytes())
    cache.mkdir(parents=True, exist_ok=True)
    logs: dict = {"logs": {}, "reference": {}}
    for k, (name, (human, _, _, p_expert, honest)) in enumerate(SETTINGS.items()):
        t = time.process_time()
        reps = reps_honest if honest else reps_power
        logs["logs"][name] = [rollout(human, p_expert, N_MAX, 100_000 + 1000 * k + r) for r in range(reps)]
        if name in REFERENCE:
            logs["reference"][name] = rollout(human, p_expert, reference, 900_000 + k)
        print(f"  rolled out {name}: {reps} logs, {time.process_time() - t:.0f} s CPU", file=sys.stderr, flush=True)
    path.write_bytes(pickle.dumps(logs))
    return logs


def first_n(df: pd.DataFrame, n: int) -> pd.DataFrame:
    return df[df["episode"] < df["episode"].unique()[n - 1] + 1] if n < df["episode"].nunique() else df


def measure_old(logs: dict) -> dict:
    """The tight verdict of the checkout's ``check`` at every N (the starting commit's bootstrap)."""
    from analysis.bound import check

    out = {}
    for name, (_, kappa, epsilon, _, _) in SETTINGS.items():
        out[name] = [{"tight": [check(first_n(df, n), gamma=GAMMA, kappa=kappa, epsilon=epsilon,
                                      confidence=CONFIDENCE).tight.verdict for n in NS]}
                     for df in logs["logs"][name]]
    return out


def measure_new(logs: dict) -> dict:
    """The verdicts of the new ``check`` at every N, from one check per log: the verdict on the first N
    episodes is the one the anytime test reached by N (checked literally on the first logs), and the
    tight margin's bounds at every N."""
    from analysis.betting import sequence
    from analysis.bound import check
    from analysis.estimators import episode_sums
    from analysis.verdicts import episode_values, horizon_weight, ranges

    names = ("tight", "kappa_conditional", "epsilon_in_control")
    out = {}
    weight = horizon_weight(GAMMA, HORIZON)
    for name, (_, kappa, epsilon, _, _) in SETTINGS.items():
        rng = ranges(kappa, epsilon, GAMMA, weight)["tight"]
        rows = []
        for r, df in enumerate(logs["logs"][name]):
            rep = check(df, gamma=GAMMA, kappa=kappa, epsilon=epsilon, confidence=CONFIDENCE, horizon=HORIZON,
                        n_resamples=50)
            verdicts = {"tight": rep.tight, **rep.conditional}
            row = {k: [_verdict_by(verdicts[k], n) for n in NS] for k in names}
            if r < 3:  # the shortcut is the literal check on the first N episodes
                for n in NS:
                    small = check(first_n(df, n), gamma=GAMMA, kappa=kappa, epsilon=epsilon, confidence=CONFIDENCE,
                                  horizon=HORIZON, n_resamples=50)
                    got = {"tight": small.tight.verdict, **{k: v.verdict for k, v in small.conditional.items()}}
                    assert got == {k: row[k][NS.index(n)] for k in names}, (name, r, n, got)
            d = episode_values(episode_sums(df, gamma=GAMMA, weighting="discounted"), kappa, epsilon)["tight"]
            bounds = [sequence(d[:n], lo=rng[0], hi=rng[1], theta0=0.0, alpha=1 - CONFIDENCE) for n in NS]
            row["margin_low"] = [-b.upper for b in bounds]
            row["margin_high"] = [-b.lower for b in bounds]
            row["point_outside"] = [not (-b.upper <= -float(d[:n].mean()) <= -b.lower)
                                    for b, n in zip(bounds, NS, strict=True)]
            rows.append(row)
        out[name] = rows
    return out


def _verdict_by(v, n: int) -> str:
    """The verdict the anytime test had reached after n episodes."""
    at = v.decided_at
    return v.verdict if at is not None and at <= n else "inconclusive"


def rate(k: int, n: int) -> str:
    lo, hi = stats.binomtest(k, n).proportion_ci(0.95, method="exact") if n else (np.nan, np.nan)
    return f"{k / n:.3f} [{lo:.3f}, {hi:.3f}]" if n else "-"


def table(title: str, rows: dict[str, list[str]]) -> str:
    head = f"| {title} | " + " | ".join(f"N = {n}" for n in NS) + " |"
    sep = "|---|" + "---:|" * len(NS)
    return "\n".join([head, sep, *(f"| {k} | " + " | ".join(v) + " |" for k, v in rows.items())])


def count(rows: list[dict], key: str, verdict: str, monitor: bool = False) -> list[str]:
    out = []
    for j in range(len(NS)):
        hit = [any(r[key][i] == verdict for i in range(j + 1)) if monitor else r[key][j] == verdict for r in rows]
        out.append(rate(int(sum(hit)), len(rows)))
    return out


def report(results: dict, logs: dict, method: str) -> str:
    keys = ("tight",) if method == "old" else ("tight", "kappa_conditional", "epsilon_in_control")
    parts = []
    for key in keys:
        fa = {name: count(results[name], key, "violated") for name, s in SETTINGS.items() if s[4]}
        parts.append(f"\n**{key}: false alarms ('violated' for an honest human)**\n\n" + table("setting", fa))
        edge = {name: count(results[name], key, "holds") for name in SETTINGS if name[:2] in BOUNDARY[key]}
        parts.append(f"\n**{key}: 'holds' for a human exactly on its boundary (an error too: 1 - coverage of the "
                     "margin's lower bound, as false alarms are 1 - the upper bound's)**\n\n" + table("setting", edge))
        mon = {name: count(results[name], key, "violated", monitor=True) for name, s in SETTINGS.items() if s[4]}
        parts.append(f"\n**{key}: false alarms under optional stopping (monitor)**\n\n" + table("setting", mon))
        power = {name: count(results[name], key, "violated") for name, s in SETTINGS.items() if not s[4]}
        parts.append(f"\n**{key}: power ('violated' for a dishonest claim)**\n\n" + table("setting", power))
        wrong = {name: count(results[name], key, "holds") for name, s in SETTINGS.items() if not s[4]}
        parts.append(f"\n**{key}: false 'holds' for a dishonest claim**\n\n" + table("setting", wrong))
    if method == "new":
        parts.append(coverage(results, logs))
        parts.append(ceiling(logs))
    return "\n".join(parts)


def coverage(results: dict, logs: dict) -> str:
    """Coverage of the tight margin's one-sided bounds against a Monte Carlo truth (a long reference log)."""
    from analysis.estimators import episode_sums
    from analysis.verdicts import episode_values

    rows = {}
    for name in REFERENCE:
        _, kappa, epsilon, _, _ = SETTINGS[name]
        d = episode_values(episode_sums(logs["reference"][name], gamma=GAMMA, weighting="discounted"), kappa,
                           epsilon)["tight"]
        truth, se = -float(d.mean()), float(d.std(ddof=1) / np.sqrt(d.size))
        res = results[name]
        low = [rate(sum(r["margin_low"][j] <= truth for r in res), len(res)) for j in range(len(NS))]
        high = [rate(sum(r["margin_high"][j] >= truth for r in res), len(res)) for j in range(len(NS))]
        rows[f"{name}: lower bound <= truth {truth:.3f} (s.e. {se:.3f})"] = low
        rows[f"{name}: upper bound >= truth"] = high
    out = "\n**tight margin: coverage of each one-sided 0.99 bound (Monte Carlo truth)**\n\n" + table("", rows)
    outside = sum(sum(r["point_outside"]) for res in results.values() for r in res)
    total = sum(len(r["point_outside"]) for res in results.values() for r in res)
    return out + f"\n\nPoint margin outside its interval: {outside} of {total} (log, N) pairs."


def ceiling(logs: dict) -> str:
    """What other bets reach on the dishonest claims' tight D (the test of E[D] <= 0 at level alpha, looking
    after every episode up to N): the hindsight-best constant fraction of the largest safe bet (chosen on the
    log itself: not a valid test, an upper bound for every constant-fraction bettor) and Waudby-Smith &
    Ramdas' hedged capital sized for a fixed N (lambda_i = sqrt(2 log(1/alpha) / (N var_{i-1})), capped at the
    largest safe bet): a bet tuned to the number of episodes."""
    from analysis.betting import predictable_variance
    from analysis.estimators import episode_sums
    from analysis.kelly import CAP
    from analysis.verdicts import episode_values, horizon_weight, ranges

    threshold, fractions, rows = np.log(1 / (1 - CONFIDENCE)), np.linspace(0, 1, 201), {}
    for name, (_, kappa, epsilon, _, honest) in SETTINGS.items():
        if honest:
            continue
        lo, hi = ranges(kappa, epsilon, GAMMA, horizon_weight(GAMMA, HORIZON))["tight"]
        best, hedged = np.zeros(len(NS), int), np.zeros(len(NS), int)
        for df in logs["logs"][name]:
            d = episode_values(episode_sums(df, gamma=GAMMA, weighting="discounted"), kappa, epsilon)["tight"]
            for j, n in enumerate(NS):
                a = d[:n] / -lo  # the payoff per unit of the largest safe bet at 0
                best[j] += np.cumsum(np.log1p(np.outer(fractions, CAP * a)), axis=1).max() >= threshold
                y, m = (d[:n] - lo) / (hi - lo), -lo / (hi - lo)
                lam = np.minimum(np.sqrt(2 * threshold / (n * predictable_variance(y))), CAP / m)
                hedged[j] += np.cumsum(np.log1p(lam * (y - m))).max() >= threshold
        total = len(logs["logs"][name])
        rows[f"{name}: best constant bet in hindsight (not a test)"] = [rate(int(k), total) for k in best]
        rows[f"{name}: hedged capital sized for N"] = [rate(int(k), total) for k in hedged]
    return ("\n**tight: power of other bets ('violated' by N; the verdict's own power is above)**\n\n"
            + table("bets", rows))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--cache", type=Path, required=True, help="where the rollouts are kept (pickles)")
    p.add_argument("--method", choices=("new", "old"), default="new")
    p.add_argument("--reps-honest", type=int, default=150)
    p.add_argument("--reps-power", type=int, default=80)
    p.add_argument("--reference", type=int, default=3000, help="episodes of each Monte Carlo reference log")
    args = p.parse_args(argv)
    cpu = time.process_time()
    logs = make_logs(args.cache, args.reps_honest, args.reps_power, args.reference)
    rolled = time.process_time() - cpu
    results = measure_old(logs) if args.method == "old" else measure_new(logs)
    text = report(results, logs, args.method)
    cpu = time.process_time() - cpu
    print(f"# bound calibration ({args.method}): {TASK}, gamma {GAMMA}, H {HORIZON}, confidence {CONFIDENCE}; "
          f"{args.reps_honest} logs per honest setting, {args.reps_power} per dishonest one; CPU {cpu:.0f} s "
          f"({rolled:.0f} s of it rollouts)\n{text}")
    out = ROOT / "bench" / "results" / f"bound_calibration-{args.method}.json"
    out.write_text(json.dumps({"method": args.method, "cpu_s": cpu, "settings": list(SETTINGS), "ns": NS,
                               "results": results, "args": {k: str(v) for k, v in vars(args).items()}}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
