"""The batched engine on a GPU: aggregate gradient updates/s of K stacked runs (``learner.device``),
fp32 and bf16, on a machine with CUDA. Runs as it is on any CUDA machine with this package installed.

    python bench/perf/gpu.py                           # K = 1 4 16 64, TD3/PVP-TD3 and DQN/PVP-DQN
    python bench/perf/gpu.py --ks 8 32 --rounds 5 --device cuda:1

The buffers stay on the CPU (as in a run: each run's balanced sampler draws its batch with its own
generator) and every batch is copied to the device; the learners, optimiser and targets live there.
Rounds interleave the contenders; rates are medians (``_common``). Writes ``bench/results/gpu.json``.
On a machine without CUDA it says so and exits 1; ``--device cpu`` runs the same contenders on the CPU (a
check that the script still runs where no GPU is lent, e.g. ``--device cpu --ks 1 2 --rounds 1 --updates 32
--fill 500``; its rates are no GPU numbers).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import torch  # noqa: E402
from _common import interleave, machine, print_table, setup_torch, summarize, write_json  # noqa: E402
from batched import stacked  # noqa: E402


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--device", default="cuda")
    p.add_argument("--ks", nargs="+", type=int, default=[1, 4, 16, 64])
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--updates", type=int, default=64, help="updates per contender and round (multiple of 32)")
    p.add_argument("--fill", type=int, default=5000)
    args = p.parse_args()
    on_cpu = args.device == "cpu"
    if not on_cpu and not torch.cuda.is_available():
        print("bench/perf/gpu.py: no CUDA device here; run it on a GPU machine (CPU numbers: bench/perf/batched.py)")
        return 1
    setup_torch()
    gpu = "cpu (no GPU)" if on_cpu else torch.cuda.get_device_name(torch.device(args.device))
    info = {**machine(), "gpu": gpu}
    sync = (lambda: None) if on_cpu else torch.cuda.synchronize
    results = {}
    for family, discrete, algos in (("td3", False, ("td3", "pvp")), ("dqn", True, ("dqn", "pvp"))):
        contenders = {f"{algo} K={k} {prec}": stacked(algo, discrete, k, args.updates, args.fill, prec, args.device,
                                                      sync)
                      for algo in algos for k in args.ks for prec in ("fp32", "bf16")}
        runs = interleave(contenders, args.rounds)
        base = f"{algos[0]} K={args.ks[0]} fp32"
        results[family] = summarize(runs, {name: base for name in runs if name != base})
        print_table(f"{family} on {info['gpu']}: aggregate gradient updates/s", results[family], "updates/s")
    path = write_json("gpu-cpu-check" if on_cpu else "gpu", {"args": vars(args), "results": results}, info)
    print(f"\nwrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
