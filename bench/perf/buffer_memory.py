"""Memory of a 1M-transition highway replay buffer: peak RSS of our ``ReplayBuffer`` (made by
``buffer_factory``) and of the balanced pair, against the previous implementation and SB3's buffer.

    python bench/perf/buffer_memory.py                # all cases, 1M transitions each
    python bench/perf/buffer_memory.py --transitions 200000 --cases ours ours-pair

Each case runs in a fresh subprocess: import everything, note the RSS, build the buffer(s) with
capacity 1M (as ``Trainer`` does for a 1M-step run), add the transitions one by one through the
public ``add`` and draw a few batches; the figure is the peak RSS (``VmHWM``, reset once the imports
are done) minus the RSS before the buffer existed. Transitions (``_common.synthetic_transitions``):
highway-shaped (35 float32 observations, 2-d actions), 300-step episodes whose observations chain
(s'_t = s_{t+1}); the balanced pair gets takeovers of mean length 10 over ~30 % of the steps (so
consecutive steps often go to different buffers). Cases: ``ours`` (one buffer), ``ours-pair``
(BalancedSampler: both buffers with capacity 1M, 1M transitions between them), ``before`` /
``before-pair`` (the buffers of git HEAD, which store s and s' separately in zero-filled tensors),
``sb3`` (SB3's ReplayBuffer, no ``optimize_memory_usage``). Writes ``bench/results/buffer_memory.json``.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import resource
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _common import ROOT, machine, print_rows, write_json  # noqa: E402

CASES = ("ours", "ours-pair", "before", "before-pair", "sb3")


def _status_mb(key: str) -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(key + ":"):
                return int(line.split()[1]) / 1024
    return float("nan")


def rss_mb() -> float:
    return _status_mb("VmRSS")


def peak_mb() -> float:
    """Peak RSS since :func:`reset_peak` (Linux's VmHWM), else since the process started."""
    hwm = _status_mb("VmHWM")
    return hwm if hwm == hwm else resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def reset_peak() -> None:
    try:  # Linux >= 4.0: "5" resets the peak RSS to the current RSS
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
    except OSError:
        pass


def child(case: str, n: int) -> dict:
    import gymnasium as gym
    import numpy as np
    import torch
    from _common import synthetic_transitions

    obs_space = gym.spaces.Box(-1.0, 1.0, (35,), np.float32)
    act_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    capacity = 1_000_000
    if case.startswith("before"):
        import importlib.util
        import tempfile

        src = subprocess.run(["git", "-C", str(ROOT), "show", "HEAD:pvp_hitl/buffers.py"], check=True,
                             capture_output=True, text=True).stdout
        path = Path(tempfile.mkdtemp()) / "buffers_before.py"
        path.write_text(src)
        spec = importlib.util.spec_from_file_location("buffers_before", path)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
    else:
        from pvp_hitl.learners import buffers as mod
    if case == "sb3":
        from stable_baselines3.common.buffers import ReplayBuffer as SB3Buffer
    stream = synthetic_transitions(n, discrete=False, human_rate=0.3 if case.endswith("pair") else 0.0)
    first = next(stream)
    gen = torch.Generator().manual_seed(0)
    if case != "sb3":  # warm up torch (its first ops load libraries and pools) on a tiny buffer
        warm = mod.BalancedSampler(mod.buffer_factory(16, obs_space, act_space))
        for tr in synthetic_transitions(16, discrete=False, seed=1):
            warm.add(**{**tr, "intervene": False})
        warm.sample(8, gen)
        del warm
    else:
        warm = SB3Buffer(16, obs_space, act_space, device="cpu", handle_timeout_termination=False)
        for tr in synthetic_transitions(16, discrete=False, seed=1):
            warm.add(tr["obs"][None], tr["next_obs"][None], tr["action"][None], np.array([0.0]), np.array([0.0]),
                     [{}])
        warm.sample(8)
        del warm
    base = rss_mb()
    reset_peak()  # the imports' own peak must not count
    if case == "sb3":
        buf = SB3Buffer(capacity, obs_space, act_space, device="cpu", handle_timeout_termination=False)
        for tr in itertools.chain([first], stream):
            buf.add(tr["obs"][None], tr["next_obs"][None], tr["action"][None], np.array([tr["reward"]]),
                    np.array([tr["done"]]), [{}])
        for _ in range(10):
            buf.sample(100)
        size = buf.size()
    else:
        factory = mod.buffer_factory(capacity, obs_space, act_space)
        buf = mod.BalancedSampler(factory) if case.endswith("pair") else factory()
        for tr in itertools.chain([first], stream):  # one at a time: nothing else is held
            buf.add(**tr)
        for _ in range(10):
            buf.sample(100, gen)
        size = buf.size
    return {"case": case, "transitions": int(size), "rss_before_mb": base, "rss_after_mb": rss_mb(),
            "peak_rss_mb": peak_mb(), "buffer_peak_mb": peak_mb() - base,
            "bytes_per_transition": (peak_mb() - base) * 2**20 / max(size, 1)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--transitions", type=int, default=1_000_000)
    p.add_argument("--cases", nargs="+", choices=CASES, default=list(CASES))
    p.add_argument("--child", help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.child:
        print(json.dumps(child(args.child, args.transitions)))
        return
    info = machine()
    results = {}
    for case in args.cases:
        print(f"  {case} ...", file=sys.stderr, flush=True)
        out = subprocess.run([sys.executable, __file__, "--child", case, "--transitions", str(args.transitions)],
                             check=True, capture_output=True, text=True, env={**os.environ, "PYTHONHASHSEED": "0"})
        results[case] = json.loads(out.stdout.strip().splitlines()[-1])
    print_rows(f"Replay memory, highway-shaped transitions (capacity 1M; {args.transitions:,} transitions added)",
               [("case", 12), ("held", 9), ("buffer MiB", 11), ("bytes/tr", 9), ("process peak MiB", 17)],
               [(case, f"{r['transitions']:,d}", f"{r['buffer_peak_mb']:.1f}", f"{r['bytes_per_transition']:.0f}",
                 f"{r['peak_rss_mb']:.1f}") for case, r in results.items()])
    path = write_json("buffer_memory", {"args": vars(args), "results": results}, info)
    print(f"\nwrote {path}")


if __name__ == "__main__":
    main()
