"""The batched engine (docs/design.md, "The batched engine"): aggregate gradient updates/s and
environment steps/s of K runs trained together, against SB3 single runs in the same process.

    python bench/perf/batched.py                                   # every part, K = 1 2 4 8 16
    python bench/perf/batched.py --parts updates --ks 1 8 --rounds 5 --precision bf16
    python bench/perf/batched.py --parts memory                    # RSS of a K = 8 highway group, 100K buffers

* ``updates``: K = 1 is the single learner (``update_throughput.ours``); K > 1 a stacked group
  (:class:`StackedTD3` / :class:`StackedDQN`), each run sampling its own pre-filled balanced buffers
  (``--fill`` synthetic transitions) with its own generator. A contender's rate is K × updates / time.
  SB3 ``TD3`` / ``DQN`` single runs (``update_throughput.sb3``) are interleaved round by round.
* ``e2e``: a :class:`pvp_hitl.run.batched.Group` of K PVP runs with the simulated human (seeds 0..K−1;
  highway: PVP-TD3, minigrid-tworoom: PVP-DQN), everything a run does (step log, buffers, the final
  evaluation excluded), against SB3 on the raw env as ``end_to_end.sb3``. Aggregate steps/s = K ×
  steps / wall time.
* ``memory``: a fresh subprocess builds a K = 8 highway PVP group with ``buffer_size`` 100K, fills each
  run's balanced buffers with 100K synthetic transitions, trains 200 steps; the peak RSS (``VmHWM``).

Ratios are medians of per-round ratios (``_common.summarize``). Writes ``bench/results/batched*.json``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _common import (  # noqa: E402
    ROOT,
    interleave,
    machine,
    print_table,
    setup_torch,
    summarize,
    synthetic_transitions,
    time_evaluations,
    write_json,
)
from end_to_end import SETUPS  # noqa: E402
from end_to_end import sb3 as sb3_e2e  # noqa: E402
from update_throughput import DQN_STEP, HIGHWAY_ACT, HIGHWAY_OBS, MINIGRID_ACT, MINIGRID_OBS, ours, sb3  # noqa: E402

from pvp_hitl.config import LearnerConfig, RunConfig  # noqa: E402
from pvp_hitl.learners.buffers import BalancedSampler, buffer_factory  # noqa: E402
from pvp_hitl.learners.dqn import DQNLearner  # noqa: E402
from pvp_hitl.learners.stacked_dqn import StackedDQN  # noqa: E402
from pvp_hitl.learners.stacked_td3 import StackedTD3  # noqa: E402
from pvp_hitl.learners.td3 import TD3Learner  # noqa: E402
from pvp_hitl.learners.variants import resolve_learner_config, variant  # noqa: E402
from pvp_hitl.run.batched import Group  # noqa: E402


def stacked(algo: str, discrete: bool, k: int, updates: int, fill: int, precision: str = "fp32",
            device: str = "cpu", sync: Any = None):
    """K learners of ``algo`` as one stacked group on pre-filled buffers; returns a timed function
    (K = 1 on the CPU in fp32: the single learner itself). ``sync`` is called at the end (CUDA timing)."""
    v = variant(algo, discrete)
    cfg = resolve_learner_config(LearnerConfig(precision=precision, device=device), v)
    if k == 1 and precision == "fp32" and device == "cpu":
        return ours(algo, discrete, updates)
    learners, samplers = [], []
    for seed in range(k):
        if discrete:
            learners.append(DQNLearner(MINIGRID_OBS.shape, MINIGRID_ACT.n, cfg, v, seed=seed, total_steps=100_000))
            factory = buffer_factory(fill, MINIGRID_OBS, MINIGRID_ACT)
        else:
            learners.append(TD3Learner(35, 2, cfg, v, seed=seed))
            factory = buffer_factory(fill, HIGHWAY_OBS, HIGHWAY_ACT)
        sampler = BalancedSampler(factory, balanced=v.balanced, use_novice=v.novice_data)
        for tr in synthetic_transitions(fill, discrete, seed=seed):
            sampler.add(**(tr if v.human else {**tr, "intervene": False, "takeover_start": False}))
        samplers.append(sampler)
    group = (StackedDQN if discrete else StackedTD3)(learners)

    def run() -> int:
        for i in range(updates):
            group.update([s.sample(cfg.batch_size, x.generator) for s, x in zip(samplers, learners, strict=True)])
            if discrete and (i + 1) % DQN_STEP == 0:
                group.end_of_step(list(range(k)))
        if sync is not None:
            sync()
        return k * updates

    run()
    return run


def part_updates(args: argparse.Namespace) -> dict:
    out = {}
    for family, discrete, algos, n in (("td3", False, ("td3", "pvp"), args.td3_updates),
                                       ("dqn", True, ("dqn", "pvp"), args.dqn_updates)):
        if family not in args.families:
            continue
        base = f"SB3 {family.upper()}"
        contenders = {base: sb3(discrete, n)}
        for precision in args.precision:
            for algo in algos:
                for k in args.ks:
                    contenders[f"{algo} K={k} {precision}"] = stacked(algo, discrete, k, n, args.fill, precision)
        runs = interleave(contenders, args.rounds)
        out[family] = summarize(runs, {name: base for name in runs if name != base})
        print_table(f"{family}: aggregate gradient updates/s", out[family], "updates/s")
        if len(args.precision) > 1:  # bf16 against fp32 at the same K, paired per round
            for name in [n for n in runs if n.endswith(" bf16")]:
                full = runs[name.replace(" bf16", " fp32")]
                ratios = [b["cpu_rate"] / f["cpu_rate"] for b, f in zip(runs[name], full, strict=True)]
                out[family][name]["cpu_ratio_vs_fp32"] = statistics.median(ratios)
                print(f"  {name}: {statistics.median(ratios):.2f}x its fp32 (cpu, median of per-round ratios)")
    return out


def group_e2e(name: str, k: int, steps: int):
    """A Group of K PVP runs (untimed construction); returns a function giving (env steps, wall s, cpu s)."""
    s = SETUPS[name]
    total = s["learning_starts"] + steps
    cfgs = [RunConfig.from_dict({"task": s["task"], "algo": "pvp", "steps": total, "seed": seed,
                                 "eval": {"every": 0, "episodes": 1},
                                 "run": {"progress": False, "checkpoint_every": 10 * total}}) for seed in range(k)]
    root = Path(tempfile.mkdtemp(prefix="bench-batched-"))
    group = Group(cfgs, [root / f"run{i}" for i in range(k)])
    evals = [time_evaluations(t) for t in group.trainers]  # the final evaluation is not part of the loop

    def run():
        w, c = time.perf_counter(), time.process_time()
        results = group.run()
        bad = [r for r in results if not isinstance(r, dict)]
        if bad:
            raise bad[0]
        eval_wall, eval_cpu = sum(e[0] for e in evals), sum(e[1] for e in evals)
        return sum(r["total_steps"] for r in results), time.perf_counter() - w - eval_wall, \
            time.process_time() - c - eval_cpu

    return run


def part_e2e(args: argparse.Namespace) -> dict:
    out = {}
    for name in args.tasks:
        ks = args.ks if name == "highway" else [k for k in args.ks if k in (1, 8)] or args.ks
        contenders = ["SB3", *[f"ours PVP K={k}" for k in ks]]
        rows: dict[str, list] = {c: [] for c in contenders}
        for r in range(args.rounds):
            order = contenders[r % len(contenders):] + contenders[:r % len(contenders)]
            for c in order:
                if c == "SB3":
                    n, wall, cpu, _ = sb3_e2e(name, args.steps, seed=r)()
                else:
                    n, wall, cpu = group_e2e(name, int(c.split("=")[1]), args.steps)()
                rows[c].append({"steps": n, "wall_s": wall, "cpu_s": cpu, "wall_rate": n / wall, "cpu_rate": n / cpu})
                print(f"  {name} round {r + 1}/{args.rounds} {c:14s} {n} steps {n / wall:8.1f}/s wall "
                      f"{n / cpu:8.1f}/s cpu", file=sys.stderr, flush=True)
        out[name] = summarize(rows, {c: "SB3" for c in contenders if c != "SB3"})
        print_table(f"{name}: aggregate environment steps/s (PVP, simulated human; SB3 on the raw env)", out[name],
                    "steps/s")
    return out


def part_memory(args: argparse.Namespace) -> dict:
    code = f"""
import sys, json, tempfile; sys.path[:0] = [{str(ROOT / 'bench')!r}, {str(ROOT / 'bench' / 'perf')!r}]
from buffer_memory import peak_mb, reset_peak, rss_mb
from _common import synthetic_transitions
from pvp_hitl.config import RunConfig
from pvp_hitl.run.batched import Group
import torch; torch.set_num_threads(1)
before = rss_mb(); reset_peak()
k, n = 8, {args.memory_transitions}
cfgs = [RunConfig.from_dict({{"task": "highway", "algo": "pvp", "steps": n, "seed": s,
        "learner": {{"buffer_size": n}}, "eval": {{"every": 0, "episodes": 1}},
        "run": {{"progress": False, "checkpoint_every": 10 * n}}}}) for s in range(k)]
root = tempfile.mkdtemp()
g = Group(cfgs, [f"{{root}}/r{{i}}" for i in range(k)])
built = rss_mb()
shape = g.trainers[0].task.observation_space.shape  # (35,): the synthetic transitions' shape
for i, t in enumerate(g.trainers):
    for tr in synthetic_transitions(n, False, seed=i):
        t.sampler.add(**tr)
    t.cfg.steps = 200
filled = rss_mb()
g.run()
print(json.dumps({{"rss_before_mb": before, "rss_built_mb": built, "rss_filled_mb": filled,
                  "rss_end_mb": rss_mb(), "peak_mb": peak_mb(), "obs_shape": list(shape),
                  "transitions_per_run": n, "runs": k}}))
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    if proc.returncode:
        raise SystemExit(proc.stderr)
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    print(f"\nK = 8 highway PVP group, {res['transitions_per_run']} transitions per run: peak RSS "
          f"{res['peak_mb']:.0f} MB (before the group: {res['rss_before_mb']:.0f} MB; built {res['rss_built_mb']:.0f}, "
          f"filled {res['rss_filled_mb']:.0f}, end {res['rss_end_mb']:.0f})")
    return res


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--parts", nargs="+", choices=["updates", "e2e", "memory"], default=["updates", "e2e", "memory"])
    p.add_argument("--ks", nargs="+", type=int, default=[1, 2, 4, 8, 16])
    p.add_argument("--families", nargs="+", choices=["td3", "dqn"], default=["td3", "dqn"])
    p.add_argument("--tasks", nargs="+", choices=list(SETUPS), default=list(SETUPS))
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--td3-updates", type=int, default=100, help="updates per contender and round")
    p.add_argument("--dqn-updates", type=int, default=64, help="updates per contender and round (multiple of 32)")
    p.add_argument("--fill", type=int, default=5000, help="synthetic transitions per run's buffers (updates)")
    p.add_argument("--steps", type=int, default=600, help="env steps per run after learning starts (e2e)")
    p.add_argument("--precision", nargs="+", choices=["fp32", "bf16"], default=["fp32"])
    p.add_argument("--memory-transitions", type=int, default=100_000)
    p.add_argument("--name", default="batched")
    args = p.parse_args()
    setup_torch()
    info = machine()
    results = {}
    for part in args.parts:
        results[part] = {"updates": part_updates, "e2e": part_e2e, "memory": part_memory}[part](args)
    commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, cwd=ROOT).stdout.strip() or \
        ((ROOT / ".commit").read_text().strip() if (ROOT / ".commit").exists() else "")  # a `git archive` copy
    path = write_json(args.name, {"commit": commit, "args": vars(args), "results": results}, info)
    print(f"\nwrote {path}")


if __name__ == "__main__":
    main()
