"""The ``pvp-hitl`` command line: ``rollout``, ``train``, ``bound``, ``sweep``, ``report``."""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable


def _rollout(argv: list[str]) -> int:
    """Roll out a fixed novice (random, biased or the expert) with a simulated human."""
    import numpy as np
    from tqdm import tqdm

    from pvp_hitl.envs.novice_env import make_novice_env
    from pvp_hitl.envs.rollout import _novice

    p = argparse.ArgumentParser(prog="pvp-hitl rollout", description=_rollout.__doc__)
    p.add_argument("--task", default="minigrid-empty")
    p.add_argument("--novice", default="random", choices=["random", "biased", "expert"])
    p.add_argument("--steps", type=int, default=5000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--epsilon", type=float, default=0.0)
    p.add_argument("--kappa", type=float, default=0.0)
    p.add_argument("--delay", type=int, default=0)
    args = p.parse_args(argv)
    if args.steps <= 0:
        p.error(f"--steps must be positive, got {args.steps}")
    human = {"epsilon": args.epsilon, "kappa": args.kappa, "delay": args.delay}
    env = make_novice_env(args.task, human, seed=args.seed)
    policy = _novice(args.novice, env.action_space, env)
    rng = np.random.default_rng(args.seed + 1)
    obs, _ = env.reset(seed=args.seed)
    totals = {"steps": 0, "episodes": 0, "successes": 0, "human_steps": 0, "violations": 0, "cost": 0.0}
    start = time.perf_counter()
    with tqdm(total=args.steps, unit="step", dynamic_ncols=True) as bar:
        for _ in range(args.steps):
            obs, _, terminated, truncated, info = env.step(policy(obs, rng))
            totals["steps"] += 1
            totals["human_steps"] += info["intervene"]
            totals["violations"] += info["violation_behavior"]
            totals["cost"] += info["cost"]
            if terminated or truncated:
                totals["episodes"] += 1
                totals["successes"] += info["success"]
                obs, _ = env.reset()
            bar.update(1)
            if totals["steps"] % 200 == 0:
                bar.set_postfix(takeover=f"{totals['human_steps'] / totals['steps']:.2f}")
    totals["intervention_rate"] = totals["human_steps"] / totals["steps"]
    totals["success_rate"] = totals["successes"] / max(totals["episodes"], 1)
    totals["steps_per_second"] = totals["steps"] / (time.perf_counter() - start)
    print(json.dumps(totals, indent=2))
    return 0


def _lazy(module: str, func: str) -> Callable[[list[str]], int]:
    def run(argv: list[str]) -> int:
        import importlib

        return getattr(importlib.import_module(module), func)(argv)

    return run


COMMANDS: dict[str, tuple[Callable[[list[str]], int], str]] = {
    "rollout": (_rollout, "roll out a fixed novice with a simulated human"),
    "train": (_lazy("pvp_hitl.run.trainer", "main"), "train a learner with a human in the loop"),
    "bound": (_lazy("analysis.cli", "bound_main"), "check the intent-violation bound on run directories"),
    "sweep": (_lazy("pvp_hitl.sweeps.spec", "main"), "run a grid of runs from a TOML spec (local pool or Ray), resumable"),
    "report": (_lazy("pvp_hitl.sweeps.report", "main"), "aggregate a sweep over seeds: report.csv, report.md, plots"),
}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] in ("-h", "--help"):
        print("usage: pvp-hitl COMMAND [ARGS]\n\ncommands:")
        for name, (_, help_text) in COMMANDS.items():
            print(f"  {name:10s} {help_text}")
        return 0 if argv else 2
    if argv[0] not in COMMANDS:
        print(f"pvp-hitl: unknown command {argv[0]!r}; known: {', '.join(COMMANDS)}", file=sys.stderr)
        return 2
    return COMMANDS[argv[0]][0](argv[1:])


if __name__ == "__main__":
    sys.exit(main())
