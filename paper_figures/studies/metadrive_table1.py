"""MetaDrive's Table 1 at 40K under two human protocols (issue 30), stage by stage through the sweep engine.

    python paper_figures/studies/metadrive_table1.py --out DIR [--stages 0 1 ...] [--workers 2] [--dry-run | --status]

The two protocols (``PROTOCOLS``):

- ``authors``: the authors' simulated human (pvp4real's ``FakeHumanEnv``, docs/design.md "The human model"):
  MetaDrive's shipped PPO expert as the teacher (``task_options.teacher = "ppo"``), a takeover whenever the
  teacher's Gaussian density at the novice's action is below 0.05 (``human.takeover_rule = "density"``),
  the human's action a draw from the teacher's Gaussian (``human.action_noise = "teacher"``);
- ``idm-guard``: this framework's default MetaDrive human: the guarded IDM teacher, a takeover on a
  violation of its 95 % ellipse or a predicted accident, the teacher's mean action.

The ablation of the authors' human (``ABLATION``, the last stages), PVP at 2 seeds each (``ppo-oracle``, which
met the goal at 2 seeds, at a third, as the PVP rows have): the PPO teacher with
this framework's oracle rule and mean actions (``ppo-oracle``: what a committed bench run, bfb13dd, reached
0.74 test success with at 40K), then one of the authors' two changes at a time: the density rule
(``ppo-density``) or the sampled actions (``ppo-sampled``). With ``authors`` (both) they say which part of the
authors' human holds PVP back, beside the loss (PVP-released) and the statistic (best-on-test).

The methods are Table 1's rows: PVP (the paper's equation), PVP-released (the NeurIPS release's loss,
``losses.released_proxy_value_loss``), HACO, HG-DAgger, IWR, BC (30K demonstration steps of the protocol's
human) and TD3 (40K, no human: one row for both protocols). Every run takes an actor snapshot every 2K
steps and evaluates it on 10 validation and 10 test scenes, so ``summary.json`` carries the final, the
val-selected and the best-on-test (the paper's statistic, optimistic) scores. The stages come in the order
that answers the issue's question first: PVP under both protocols, then the baselines at seed 0, then
the remaining seeds (PVP 3, the others 2).

Run it from a git worktree at a fixed commit (``README.md`` here); each stage appends the commit, the CPU
and the time to ``DIR/README.txt``; finished runs are skipped and unfinished ones resumed.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from paper_figures.studies.human_study import run_specs  # noqa: E402

# the keys that set each protocol's human (on top of the perfect human: epsilon = kappa = delay = 0); every
# run id carries them, so a run's directory names its protocol
PROTOCOLS: dict[str, dict] = {
    "authors": {"task_options.teacher": "ppo", "human.takeover_rule": "density", "human.action_noise": "teacher"},
    "idm-guard": {"task_options.teacher": "idm-guard", "human.takeover_rule": "oracle", "human.action_noise": "none"},
    "ppo-oracle": {"task_options.teacher": "ppo", "human.takeover_rule": "oracle", "human.action_noise": "none"},
    "ppo-density": {"task_options.teacher": "ppo", "human.takeover_rule": "density", "human.action_noise": "none"},
    "ppo-sampled": {"task_options.teacher": "ppo", "human.takeover_rule": "oracle", "human.action_noise": "teacher"},
}
ABLATION = ("ppo-oracle", "ppo-density", "ppo-sampled")  # the authors' human, one part at a time
# 20 snapshots of 10 validation + 10 test scenes: a stuck novice plays every scene to MetaDrive's time limit, so
# an evaluation costs up to ~2 CPU-s a scene (issue 29's whole-run timing): 400 scenes a run is about as much
# as its training; the final and val-selected scores pool the seeds' scenes
BASE = {"task": "metadrive", "steps": 40_000, "eval": {"every": 2_000, "episodes": 10}}
STEPS = {"bc": 30_000}  # BC: Table 1's 30K demonstration steps
# (methods, seeds, protocols) in the order that answers the question first; a stage is one sweep (its runs
# go in parallel with --workers), so each keeps one step budget and at least two runs where it can
STAGES: list[tuple[list[str], list[int], list[str]]] = [
    (["pvp"], [0], ["authors", "idm-guard"]),
    (["pvp-released", "hg-dagger"], [0], ["authors"]),
    (["haco", "iwr"], [0], ["authors"]),
    (["pvp"], [1, 2], ["authors"]),
    (["bc"], [0, 1], ["authors"]),
    (["td3"], [0, 1], []),
    (["pvp-released", "hg-dagger", "haco", "iwr"], [1], ["authors"]),
    (["pvp"], [1, 2], ["idm-guard"]),
    (["pvp-released", "hg-dagger", "haco", "iwr"], [0, 1], ["idm-guard"]),
    (["bc"], [0, 1], ["idm-guard"]),
    # the ablation: one protocol per stage (they share the teacher: one stage's axes would cross them)
    *[(["pvp"], [seed], [protocol]) for seed in (0, 1) for protocol in ABLATION],
    (["pvp"], [2], ["ppo-oracle"]),  # the protocol that met the goal at 2 seeds: a third, as for the PVP rows
]


def stage_spec(stage: int) -> dict:
    """The sweep spec of one stage (no protocols: the no-human TD3 runs)."""
    algos, seeds, protocols = STAGES[stage]
    steps = {STEPS.get(a, BASE["steps"]) for a in algos}
    if len(steps) != 1:
        raise ValueError(f"stage {stage} mixes step budgets {sorted(steps)}: give each its own stage")
    axes: dict[str, list] = {"seed": seeds, "algo": algos}
    exclude = []
    if protocols:
        keys = list(PROTOCOLS[protocols[0]])
        axes = {k: [PROTOCOLS[p][k] for p in protocols] for k in keys} | axes
        # only each protocol's own combination: drop every pair of keys taken from two protocols
        for i, a in enumerate(keys):
            for b in keys[i + 1:]:
                exclude += [{a: PROTOCOLS[p][a], b: PROTOCOLS[q][b]} for p in protocols for q in protocols if p != q]
    spec = {"batch": 1, "base": {**BASE, "steps": steps.pop()}, "axes": axes}
    return spec | ({"exclude": exclude} if exclude else {})


def all_specs() -> list[dict]:
    """Every sweep spec of the plan, in stage order."""
    return [stage_spec(stage) for stage in range(len(STAGES))]


def protocol_of(config: dict) -> str:
    """The protocol a run's ``config.toml`` (as a dict) ran under: a name of ``PROTOCOLS``, "none" (TD3) or
    "other"."""
    if config.get("algo") == "td3":
        return "none"
    defaults = {"task_options.teacher": "idm-guard", "human.takeover_rule": "oracle", "human.action_noise": "none"}

    def value(key: str) -> object:
        table, name = key.split(".")
        return config.get(table, {}).get(name, defaults[key])

    return next((name for name, keys in PROTOCOLS.items() if all(value(k) == v for k, v in keys.items())), "other")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True)
    parser.add_argument("--stages", type=int, nargs="*", help="stage numbers (default: all, in order)")
    parser.add_argument("--workers", type=int, default=1, help="runs in parallel")
    parser.add_argument("--dry-run", action="store_true", help="list the specs and run ids, run nothing")
    parser.add_argument("--status", action="store_true", help="how far each stage is in --out, run nothing")
    args = parser.parse_args(argv)
    stages = args.stages if args.stages else range(len(STAGES))
    run_specs([(f"stage {stage}", stage_spec(stage)) for stage in stages], Path(args.out), args.workers, args.dry_run,
              args.status)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
