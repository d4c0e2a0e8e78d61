"""Behaviour-unchanged check: short runs of every learner, fingerprinted, to compare two commits.

    python bench/equivalence.py OUT.json [--workdir DIR]
    python bench/equivalence.py --compare BEFORE.json AFTER.json

Each case is ``pvp-hitl train`` through the public CLI (so the script runs unchanged on any
commit: run it with ``PYTHONPATH`` set to that commit's checkout), 300 steps, seed 0, learning from
step 100, one evaluation episode at the end: every learner, SB3's ``sac`` and the expert alone
(``run/external.py``), and two ``pvp-hitl sweep --batch 4`` groups (seeds 0-3 of PVP on minigrid-empty
and on highway: the batched engine). The fingerprint of a run is the SHA-256 of every tensor of
``weights.pt`` (by name, raw bytes) and of ``summary.json`` without how the run ran (its timings and
group size). ``--compare`` prints the cases whose fingerprints differ and exits 1 if any do.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import torch

CASES = [("minigrid-empty", a) for a in ("pvp", "dqn", "pvp-no-bb", "hg-dagger", "iwr", "bc")] + [
    ("highway", a) for a in ("pvp", "td3", "pvp-no-bb", "haco", "hg-dagger", "iwr", "bc", "sac", "expert")
]
GROUPS = [("minigrid-empty", "pvp"), ("highway", "pvp")]  # pvp-hitl sweep --batch 4, seeds 0-3
TIMINGS = ("steps_per_second", "wall_time", "cpu_time", "group_size", "timings")  # how a run ran
CONFIG = "[learner]\nlearning_starts = 100\n\n[eval]\nevery = 0\nepisodes = 1\n\n[run]\nprogress = false\n"
SPEC = """batch = 4
[base]
task = "{task}"
algo = "{algo}"
steps = 300
[base.learner]
learning_starts = 100
[base.eval]
every = 0
episodes = 1
[axes]
seed = [0, 1, 2, 3]
"""


def fingerprint(run: Path) -> dict[str, str]:
    weights = torch.load(run / "weights.pt", map_location="cpu", weights_only=True)
    h = hashlib.sha256()
    for name in sorted(weights):
        h.update(name.encode())
        h.update(weights[name].detach().contiguous().numpy().tobytes())
    summary = {k: v for k, v in json.loads((run / "summary.json").read_text()).items() if k not in TIMINGS}
    text = json.dumps(summary, sort_keys=True)
    return {"weights": h.hexdigest(), "summary": hashlib.sha256(text.encode()).hexdigest(), "summary_json": text}


def run_all(out: Path, workdir: Path) -> None:
    workdir.mkdir(parents=True, exist_ok=True)
    cfg = workdir / "equivalence.toml"
    cfg.write_text(CONFIG)
    result = {}
    for task, algo in CASES:
        run = workdir / f"{task}-{algo}"
        cmd = [sys.executable, "-m", "pvp_hitl.cli", "train", "--task", task, "--algo", algo, "--steps", "300",
               "--seed", "0", "--config", str(cfg), "--out", str(run)]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise SystemExit(f"{task} {algo} failed:\n{proc.stdout}\n{proc.stderr}")
        result[f"{task}/{algo}"] = fingerprint(run)
        print(f"{task:16s} {algo:10s} {result[f'{task}/{algo}']['weights'][:16]}", flush=True)
    for task, algo in GROUPS:
        sweep, spec = workdir / f"batch4-{task}-{algo}", workdir / f"batch4-{task}-{algo}.toml"
        spec.write_text(SPEC.format(task=task, algo=algo))
        cmd = [sys.executable, "-m", "pvp_hitl.cli", "sweep", str(spec), "--out", str(sweep), "--workers", "1",
               "--no-progress"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        runs = sorted(p for p in (sweep / "runs").iterdir() if p.is_dir()) if (sweep / "runs").is_dir() else []
        if proc.returncode != 0 or len(runs) != 4:
            raise SystemExit(f"batch4 {task} {algo} failed:\n{proc.stdout}\n{proc.stderr}")
        for run in runs:
            seed = json.loads((run / "summary.json").read_text())["seed"]
            result[f"batch4/{task}/{algo}/s{seed}"] = fingerprint(run)
            print(f"batch4 {task:9s} {algo:10s} s{seed} {result[f'batch4/{task}/{algo}/s{seed}']['weights'][:16]}",
                  flush=True)
    commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
    out.write_text(json.dumps({"commit": commit, "cases": result}, indent=2))


def compare(before: Path, after: Path) -> int:
    a, b = json.loads(before.read_text()), json.loads(after.read_text())
    bad = 0
    for case, fp in a["cases"].items():
        other = b["cases"].get(case)
        same = other is not None and other["weights"] == fp["weights"] and other["summary"] == fp["summary"]
        bad += not same
        print(f"{case:28s} {'identical' if same else 'DIFFERENT'}")
    print(f"{a['commit'][:10]} -> {b['commit'][:10]}: {len(a['cases']) - bad} of {len(a['cases'])} identical")
    return 1 if bad else 0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out", nargs="?", type=Path)
    p.add_argument("--workdir", type=Path)
    p.add_argument("--compare", nargs=2, type=Path, metavar=("BEFORE", "AFTER"))
    args = p.parse_args()
    if args.compare:
        return compare(*args.compare)
    if args.out is None:
        p.error("OUT.json is required (or --compare BEFORE AFTER)")
    run_all(args.out, args.workdir or Path(tempfile.mkdtemp(prefix="equivalence-")))
    return 0


if __name__ == "__main__":
    sys.exit(main())
