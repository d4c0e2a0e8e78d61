"""Is the highway observation learnable? HG-DAgger-style imitation of the expert under each observation.

    python bench/experiments/highway_observation.py [--seeds 0] [--episodes 30]

For each ``observation_kind`` of the ``highway`` task (``kinematics``: highway-env's Kinematics rows;
``lanes``: :mod:`pvp_hitl.tasks.highway.observation`) and seed: 5,000 steps of the expert driving, then 3 rounds
of 3,000 steps in which the novice drives and the expert takes over whenever the oracle flags the
novice's action (HG-DAgger's gate); every visited state is labelled with the expert's action and the
network (2 x 256 ReLU, tanh output, Adam 1e-3, 3,000 steps of batch 256 on the aggregate, re-initialised
each round) is refit after the demonstrations and after each round. Prints test success and crash rate
on ``--episodes`` test episodes after each fit. Same expert, same budget, same learner: only the
observation differs. Writes ``bench/results/highway_observation.json``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from _common import machine, write_json  # noqa: E402

from pvp_hitl.tasks import make_task  # noqa: E402

DEMO_STEPS, ROUND_STEPS, ROUNDS, FIT_STEPS = 5000, 3000, 3, 3000


def fit(xs: np.ndarray, ys: np.ndarray, seed: int) -> torch.nn.Module:
    """A fresh 2 x 256 MLP regressed onto the expert's actions."""
    torch.manual_seed(seed)
    x, y = torch.as_tensor(xs), torch.as_tensor(ys)
    net = torch.nn.Sequential(torch.nn.Linear(x.shape[1], 256), torch.nn.ReLU(), torch.nn.Linear(256, 256),
                              torch.nn.ReLU(), torch.nn.Linear(256, 2), torch.nn.Tanh())
    opt = torch.optim.Adam(net.parameters(), 1e-3)
    gen = torch.Generator().manual_seed(seed)
    for _ in range(FIT_STEPS):
        idx = torch.randint(0, len(x), (256,), generator=gen)
        loss = ((net(x[idx]) - y[idx]) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    return net


def act(net: torch.nn.Module, obs: np.ndarray) -> np.ndarray:
    with torch.no_grad():
        return net(torch.as_tensor(obs)[None])[0].numpy()


def collect(task, steps: int, net: torch.nn.Module | None, rng: np.random.Generator, xs: list, ys: list) -> None:
    """``steps`` labelled steps on training seeds; the novice ``net`` drives, gated by the oracle (None: expert)."""
    done = 0
    while done < steps:
        obs, _ = task.reset(seed=int(rng.choice(task.train_seeds)))
        while done < steps:
            state = task.state()
            expert = task.expert(state)
            xs.append(obs)
            ys.append(expert)
            done += 1
            action = expert if net is None else act(net, obs)
            if net is not None and task.oracle(state, action):
                action = expert
            obs, _, terminated, truncated, _ = task.step(action)
            if terminated or truncated:
                break


def evaluate(task, net: torch.nn.Module, episodes: int) -> dict[str, float]:
    success = crash = 0
    for seed in list(task.test_seeds)[:episodes]:
        obs, _ = task.reset(seed=seed)
        while True:
            obs, _, terminated, truncated, info = task.step(act(net, obs))
            if terminated or truncated:
                break
        success += bool(info["success"])
        crash += bool(info["crashed"])
    return {"success": success / episodes, "crash": crash / episodes}


def run(kind: str, seed: int, episodes: int) -> list[dict]:
    task = make_task("highway", observation_kind=kind)
    rng = np.random.default_rng(seed)
    xs: list = []
    ys: list = []
    rows, net = [], None
    for r in range(ROUNDS + 1):
        collect(task, DEMO_STEPS if r == 0 else ROUND_STEPS, net, rng, xs, ys)
        net = fit(np.asarray(xs, dtype=np.float32), np.asarray(ys, dtype=np.float32), seed + r)
        rows.append({"round": r, "labelled_steps": len(xs), **evaluate(task, net, episodes)})
        print(f"{kind:10s} seed {seed} round {r} ({len(xs):5d} steps): success {rows[-1]['success']:.2f} "
              f"crash {rows[-1]['crash']:.2f}", flush=True)
    task.close()
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--episodes", type=int, default=30)
    args = parser.parse_args()
    torch.set_num_threads(1)
    info, start = machine(), time.time()
    results = {kind: {seed: run(kind, seed, args.episodes) for seed in args.seeds} for kind in ("kinematics", "lanes")}
    path = write_json("highway_observation", {"results": results, "episodes": args.episodes,
                                              "wall_time": time.time() - start}, info)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
