"""End-to-end environment steps/s: a PVP run with the simulated human against Stable-Baselines3 on the
raw environment, with the same update schedule.

    python bench/perf/end_to_end.py                          # highway and minigrid, 3 rounds
    python bench/perf/end_to_end.py --tasks highway --rounds 5 --steps 2000

* highway: ours = ``pvp-hitl train --task highway --algo pvp`` (PVP-TD3; the simulated human inside
  ``NoviceEnv``, step log, everything a run does) vs SB3 ``TD3`` on the same simulator without a human
  (``Highway().env``, i.e. highway-env's ``highway-fast`` with our configuration; SB3 flattens the
  5×7 Kinematics observation), Gaussian action noise 0.1. Both: MLP 256×2, batch 100, one gradient
  step per environment step, learning from step 100.
* minigrid (two room): ours = ``--algo pvp`` (PVP-DQN) vs SB3 ``DQN`` on ``ImgObsWrapper`` of the raw
  ``MiniGrid-MultiRoom-N2-S4-v0``, our CNN's layers as its features extractor (stock ``nn.Conv2d``
  forward, see ``update_throughput.py``). Both: batch 256, 32 gradient steps per environment step
  (appendix F), polyak target update every step, learning from step 50.

A run is ``learning_starts + --steps`` environment steps; the rate is steps / wall time of the
training loop (construction and our final evaluation excluded). Rounds interleave the contenders.
Writes ``bench/results/end_to_end.json``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402
from _common import machine, setup_torch, time_evaluations, write_json  # noqa: E402
from update_throughput import sb3_dqn_kwargs, sb3_td3_kwargs  # noqa: E402

from pvp_hitl.config import RunConfig  # noqa: E402
from pvp_hitl.run.trainer import Trainer  # noqa: E402

SETUPS = {
    "highway": {"task": "highway", "learning_starts": 100, "gradient_steps": 1, "batch_size": 100},
    "minigrid": {"task": "minigrid-tworoom", "learning_starts": 50, "gradient_steps": 32, "batch_size": 256},
}


def _timed(obj, method: str, acc: dict, key: str) -> None:
    """Wrap ``obj.method`` to add its wall time to ``acc[key]`` (for the time breakdown)."""
    inner = getattr(obj, method)

    def wrapper(*args, **kwargs):
        start = time.perf_counter()
        try:
            return inner(*args, **kwargs)
        finally:
            acc[key] = acc.get(key, 0.0) + time.perf_counter() - start

    setattr(obj, method, wrapper)


def ours(name: str, steps: int, seed: int):
    """Build a PVP run (untimed); return a function that runs it and returns (steps, wall s, cpu s)."""
    s = SETUPS[name]
    total = s["learning_starts"] + steps
    cfg = RunConfig.from_dict({"task": s["task"], "algo": "pvp", "steps": total, "seed": seed,
                               "eval": {"every": 0, "episodes": 1},
                               "run": {"progress": False, "checkpoint_every": 10 * total}})
    out = Path(tempfile.mkdtemp(prefix="bench-e2e-")) / "run"
    trainer = Trainer(cfg, out)
    spent = time_evaluations(trainer)  # the final evaluation is not part of the training loop
    parts: dict[str, float] = {}
    _timed(trainer.task, "apply_checked", parts, "simulator_s")  # the raw task step inside the shared-control step
    _timed(trainer.env, "step", parts, "env_step_s")  # shared control + human + simulator
    _timed(trainer.learner, "update", parts, "learn_s")
    _timed(trainer.sampler, "sample", parts, "learn_s")

    def run():
        w, c = time.perf_counter(), time.process_time()
        summary = trainer.run()
        wall, cpu = time.perf_counter() - w - spent[0], time.process_time() - c - spent[1]
        return summary["total_steps"], wall, cpu, {"intervention_rate": summary["intervention_rate"], **parts}

    return run


def sb3(name: str, steps: int, seed: int):
    from stable_baselines3 import DQN, TD3
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.noise import NormalActionNoise

    s = SETUPS[name]
    total = s["learning_starts"] + steps
    common = dict(buffer_size=total, learning_starts=s["learning_starts"], train_freq=1,
                  gradient_steps=s["gradient_steps"], verbose=0)
    if name == "highway":
        from pvp_hitl.tasks.highway import Highway

        env = Highway().env  # the raw simulator (no human, no oracle, no step record)
        kwargs = {**sb3_td3_kwargs(), "seed": seed}
        model = TD3("MlpPolicy", env, action_noise=NormalActionNoise(np.zeros(2), 0.1 * np.ones(2)), **common,
                    **kwargs)
    else:
        import gymnasium as gym
        import minigrid  # noqa: F401  (registers the envs)
        from minigrid.wrappers import ImgObsWrapper

        env = ImgObsWrapper(gym.make("MiniGrid-MultiRoom-N2-S4-v0"))
        model = DQN("CnnPolicy", env, **common, **{**sb3_dqn_kwargs(), "seed": seed})

    model.set_logger(Logger(folder=None, output_formats=[]))  # SB3's default logger makes /tmp/SB3-<time>/
    parts: dict[str, float] = {}
    _timed(env, "step", parts, "simulator_s")
    _timed(env, "step", parts, "env_step_s")
    _timed(model, "train", parts, "learn_s")

    def run():
        w, c = time.perf_counter(), time.process_time()
        model.learn(total_timesteps=total, progress_bar=False)
        return model.num_timesteps, time.perf_counter() - w, time.process_time() - c, parts

    return run


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tasks", nargs="+", choices=list(SETUPS), default=list(SETUPS))
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--steps", type=int, default=2000, help="environment steps after learning starts")
    args = p.parse_args()
    setup_torch()
    info = machine()
    results = {}
    for name in args.tasks:
        contenders = {"ours PVP": ours, "SB3": sb3}
        rows: dict[str, list[dict]] = {k: [] for k in contenders}
        for r in range(args.rounds):
            order = list(contenders) if r % 2 == 0 else list(contenders)[::-1]
            for kind in order:
                run = contenders[kind](name, args.steps, seed=r)
                n, wall, cpu, extra = run()
                rows[kind].append({"steps": n, "wall_s": wall, "cpu_s": cpu, "steps_per_s": n / wall,
                                   "steps_per_cpu_s": n / cpu, **extra})
                print(f"  {name} round {r + 1}/{args.rounds} {kind:9s} {n} steps in {wall:.1f}s: "
                      f"{n / wall:.1f} steps/s wall, {n / cpu:.1f} steps/cpu-s", file=sys.stderr, flush=True)
        ratios = [a["steps_per_s"] / b["steps_per_s"] for a, b in zip(rows["ours PVP"], rows["SB3"], strict=True)]
        ratios_cpu = [a["steps_per_cpu_s"] / b["steps_per_cpu_s"]
                      for a, b in zip(rows["ours PVP"], rows["SB3"], strict=True)]
        results[name] = {"setup": SETUPS[name], "rounds": rows, "ratio_wall": statistics.median(ratios),
                         "ratio_cpu": statistics.median(ratios_cpu), "ratios_wall": ratios,
                         **{f"{k}_steps_per_s": statistics.median(x["steps_per_s"] for x in v)
                            for k, v in rows.items()},
                         **{f"{k}_steps_per_cpu_s": statistics.median(x["steps_per_cpu_s"] for x in v)
                            for k, v in rows.items()}}
    print(f"\nEnd-to-end environment steps/s ({args.steps} steps after learning starts; medians over rounds)")
    print(f"{'task':10s} {'ours PVP':>10s} {'SB3':>10s} {'ratio wall':>11s} {'ratio cpu':>10s}")
    for name, r in results.items():
        print(f"{name:10s} {r['ours PVP_steps_per_s']:10.1f} {r['SB3_steps_per_s']:10.1f} {r['ratio_wall']:10.2f}x "
              f"{r['ratio_cpu']:9.2f}x")
    print("\nWhere a step's time goes (ms per environment step, medians): simulator = the raw env step; env = the")
    print("whole env step (ours: + shared control and human); learn = sampling + gradient updates")
    print(f"{'task':10s} {'contender':9s} {'total':>7s} {'simulator':>10s} {'env':>7s} {'learn':>7s}")
    for name, r in results.items():
        for kind, rows in r["rounds"].items():
            med = {k: statistics.median(1e3 * x.get(k, x["wall_s"]) / x["steps"] for x in rows)
                   for k in ("wall_s", "simulator_s", "env_step_s", "learn_s")}
            print(f"{name:10s} {kind:9s} {med['wall_s']:7.2f} {med['simulator_s']:10.2f} {med['env_step_s']:7.2f} "
                  f"{med['learn_s']:7.2f}")
    name = "end_to_end" if set(args.tasks) == set(SETUPS) else "end_to_end-" + "-".join(args.tasks)
    path = write_json(name, {"args": vars(args), "results": results}, info)
    print(f"\nwrote {path}")


if __name__ == "__main__":
    main()
