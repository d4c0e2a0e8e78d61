"""Wall time of one 16-run sweep: local pool with 1 worker, with 2 workers, and Ray (local instance).

Each measurement is a fresh ``pvp-hitl sweep`` process into a fresh directory, so every one pays the
same start-up (interpreter, imports, fork server or Ray instance); the sum of the runs' own durations
from the index is reported beside it. The runs are tiny PVP runs on minigrid-empty (4 ε × 4 seeds).

    python bench/perf/sweep_scaling.py [--steps 300] [--repeats 1] [--modes local1 local2 ray]

Prints a table with the ratios to the 1-worker time and writes bench/results/sweep_scaling.json.
Before and after, a calibration measures the parallelism the machine gives right now (a pure-Python
busy loop alone vs two at once in a process pool): on a shared machine other people's jobs can leave
barely one core, and then no sweep can go faster with 2 workers.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import multiprocessing as mp
import os
import platform
import shutil
import sqlite3
import subprocess
import sys
import tempfile
import time
from pathlib import Path

MODES = {"local1": ["--workers", "1"], "local2": ["--workers", "2"], "ray": ["--backend", "ray", "--workers", "2"]}
RESULTS = Path(__file__).resolve().parents[1] / "results" / "sweep_scaling.json"


def _busy(n: int = 5_000_000) -> float:
    start, total = time.perf_counter(), 0
    for i in range(n):
        total += i
    return time.perf_counter() - start


def effective_cores() -> float:
    """2 x (time of one busy loop alone) / (wall time of two at once): ~2 on an idle 2-core machine."""
    with cf.ProcessPoolExecutor(2, mp_context=mp.get_context("spawn")) as pool:
        pool.submit(_busy, 10).result()
        alone = pool.submit(_busy).result()
        start = time.perf_counter()
        for f in [pool.submit(_busy), pool.submit(_busy)]:
            f.result()
        return 2 * alone / (time.perf_counter() - start)


def write_spec(path: Path, steps: int) -> None:
    path.write_text(f"""[base]
task = "minigrid-empty"
algo = "pvp"
steps = {steps}
[base.learner]
batch_size = 32
learning_starts = 20
gradient_steps = 2
[base.eval]
every = 0
episodes = 2
[base.run]
progress = false
checkpoint_every = 100
[axes]
"human.epsilon" = [0.0, 0.1, 0.2, 0.3]
seed = [0, 1, 2, 3]
""")


def measure(spec: Path, out: Path, extra: list[str]) -> dict[str, float]:
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "pvp_hitl.cli", "sweep", str(spec), "--out", str(out),
                           "--no-progress", *extra], capture_output=True, text=True)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise SystemExit(f"sweep failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    db = sqlite3.connect(out / "index.sqlite")
    durations = [r[0] for r in db.execute("SELECT duration FROM runs WHERE status = 'done'")]
    db.close()
    if len(durations) != 16:
        raise SystemExit(f"expected 16 done runs, got {len(durations)}")
    return {"wall": wall, "run_time_sum": sum(durations), "run_time_mean": sum(durations) / len(durations)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--repeats", type=int, default=1)
    p.add_argument("--modes", nargs="+", default=list(MODES), choices=list(MODES))
    args = p.parse_args()
    modes = list(args.modes)
    if "ray" in modes:
        try:
            import ray  # noqa: F401
        except ImportError:
            print("ray is not installed (pip install 'pvp-hitl[ray]'): skipping the ray mode")
            modes.remove("ray")
    tmp = Path(tempfile.mkdtemp(prefix="sweep_scaling_"))
    try:
        spec = tmp / "spec.toml"
        write_spec(spec, args.steps)
        results: dict[str, list[dict[str, float]]] = {m: [] for m in modes}
        load_before, cores_before = os.getloadavg(), effective_cores()
        print(f"effective cores now: {cores_before:.2f}", flush=True)
        for rep in range(args.repeats):
            for mode in modes:
                out = tmp / f"{mode}-{rep}"
                results[mode].append(measure(spec, out, MODES[mode]))
                print(f"  {mode} #{rep}: {results[mode][-1]['wall']:.1f} s", flush=True)
                shutil.rmtree(out)
        load_after, cores_after = os.getloadavg(), effective_cores()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    best = {m: min(r["wall"] for r in rs) for m, rs in results.items()}
    base = best.get("local1")
    print(f"\n16 runs of {args.steps} steps, {os.cpu_count()} CPUs, best of {args.repeats}; "
          f"load average before {load_before[0]:.2f}, after {load_after[0]:.2f}; "
          f"effective cores (calibration) before {cores_before:.2f}, after {cores_after:.2f}")
    print(f"{'mode':8s} {'wall s':>8s} {'sum of runs s':>14s} {'speed-up vs 1 worker':>21s}")
    for m in modes:
        r = min(results[m], key=lambda x: x["wall"])
        ratio = f"{base / best[m]:.2f}x" if base else "-"
        print(f"{m:8s} {best[m]:8.1f} {r['run_time_sum']:14.1f} {ratio:>21s}")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps({
        "runs": 16, "steps": args.steps, "repeats": args.repeats, "cpus": os.cpu_count(),
        "python": platform.python_version(), "load_average_before": load_before, "load_average_after": load_after,
        "effective_cores_before": cores_before, "effective_cores_after": cores_after,
        "results": results, "best_wall": best,
        "speedup_vs_local1": {m: base / best[m] for m in modes} if base else None,
    }, indent=2))
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
