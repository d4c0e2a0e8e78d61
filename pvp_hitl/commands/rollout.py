"""``pvp-hitl rollout``: a fixed novice (random, biased or the expert) with a simulated human, totals as JSON."""

from __future__ import annotations

import argparse
import json

from pvp_hitl.cli import fail
from pvp_hitl.commands.human_flags import add_human_flags, human_from_flags


def parser() -> argparse.ArgumentParser:
    """``rollout``'s flags, each with its default in its help."""
    from pvp_hitl.envs.rollout import NOVICES

    p = argparse.ArgumentParser(prog="pvp-hitl rollout", description=main.__doc__)
    p.add_argument("--task", default="minigrid-empty", help="a registered task id (default minigrid-empty)")
    p.add_argument("--novice", default="random", choices=NOVICES,
                   help="the fixed novice whose proposals the human judges (default random)")
    p.add_argument("--steps", type=int, default=5000, help="environment steps to roll out (default 5000)")
    p.add_argument("--seed", type=int, default=0, help="seeds the task, the novice and the human (default 0)")
    add_human_flags(p)
    return p


def main(argv: list[str]) -> int:
    """Roll out a fixed novice (random, biased or the expert) with a simulated human."""
    from pvp_hitl.envs.rollout import rollout_totals

    p = parser()
    args = p.parse_args(argv)
    if args.steps <= 0:
        p.error(f"--steps must be positive, got {args.steps}")
    try:
        totals = rollout_totals(args.task, human=human_from_flags(args), novice=args.novice, steps=args.steps,
                                seed=args.seed, progress=True)
    except ValueError as err:
        return fail("rollout", err)
    print(json.dumps(totals, indent=2))
    return 0
