"""``pvp-hitl train``: its flags, the RunConfig they give (:func:`config_from_args`), and train or resume."""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pvp_hitl.cli import fail, stopped_at_once
from pvp_hitl.commands.human_flags import HUMAN_FLAGS, add_human_flags

if TYPE_CHECKING:
    from pvp_hitl.config import RunConfig

CONFIG_FLAGS = [("task", "task"), ("algo", "algo"), ("steps", "steps"), ("seed", "seed"), ("human", "human.kind"),
                ("human_rate", "human.rate"), *HUMAN_FLAGS, ("eval_every", "eval.every"),
                ("eval_episodes", "eval.episodes"), ("tensorboard", "run.tensorboard"),
                ("monitor_bound", "run.monitor_bound")]
# how a person's run stopped (summary.json's stopped_by), for the one line train and eval print
PERSON_STOPS = {"human": "the person pressed Esc", "window_closed": "the person closed the window",
                "window_destroyed": "the window was destroyed", "display_lost": "the display was lost"}


def parser() -> argparse.ArgumentParser:
    """``train``'s flags; a flag's default is None (not given: the config's value stands)."""
    from pvp_hitl.config import MONITOR_BOUND, RunConfig
    from pvp_hitl.learners.variants import ALGOS
    from pvp_hitl.tasks import task_ids
    from pvp_hitl.validation import HUMAN_KINDS

    d = RunConfig()
    p = argparse.ArgumentParser(
        prog="pvp-hitl train",
        description="Train a learner with a human in the loop into a run directory (config.toml, steps.csv, "
                    "eval.csv, summary.json, checkpoint.pt, weights.pt). Flags override --config, which overrides "
                    "the defaults of pvp_hitl/config.py (the paper's appendix).")
    p.add_argument("--task", help=f"task id ({', '.join(task_ids())}, or one your package registers: docs/tasks.md)",
                   default=None, metavar="ID")
    p.add_argument("--algo", choices=list(ALGOS), default=None, help=f"algorithm (default {d.algo})")
    p.add_argument("--steps", type=int, help=f"environment steps in all (default {d.steps}); with --resume: "
                                             "extend the run to this many steps")
    p.add_argument("--seed", type=int, help=f"seed of everything (default {d.seed})")
    p.add_argument("--out", help="the run directory (new or empty)")
    p.add_argument("--config", help="a TOML file with a RunConfig (the layout of a run's config.toml)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="any config key, e.g. --set learner.lr=3e-4 --set human.delay=2 (TOML values)")
    p.add_argument("--resume", metavar="DIR", help="continue the run in DIR from its last checkpoint")
    p.add_argument("--human", choices=list(HUMAN_KINDS), help=f"who shares control (default {d.human.kind})")
    p.add_argument("--human-rate", type=float, metavar="HZ", help="a person at a keyboard or gamepad, continuous "
                   "tasks: steps per second (default 5: highway at half its real time)")
    add_human_flags(p)
    p.add_argument("--eval-every", type=int, help=f"evaluate every N steps, 0 = only at the end "
                                                  f"(default {d.eval.every})")
    p.add_argument("--eval-episodes", type=int, help=f"test episodes per evaluation (default {d.eval.episodes})")
    p.add_argument("--tensorboard", action="store_true", default=None, help="also write TensorBoard logs")
    p.add_argument("--monitor-bound", nargs="?", const="log", choices=list(MONITOR_BOUND), default=None,
                   help="watch the bound as training goes: after every episode the anytime-valid tests of pvp-hitl "
                        "bound (the task's time limit, the human's kappa and epsilon, confidence 0.99) go to "
                        "DIR/bound_monitor.csv; 'stop' also stops the run (checkpoint, summary, exit 1) when the "
                        "tight verdict becomes violated (default: run.monitor_bound, 'off'; the flag alone: log)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--allow-edited", action="store_true", help="with --resume: go on, with a warning, over an "
                                                               "eval.csv that differs from the checkpoint's")
    return p


def toml_value(text: str) -> Any:
    """A ``--set`` value as TOML reads it (``3e-4``, ``true``, ``[1, 2]``); a bare word is a string."""
    import tomllib

    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text  # a bare word: a string


def config_from_args(args: argparse.Namespace) -> RunConfig:
    """The RunConfig of ``--config`` (or the defaults) with the flags and ``--set`` values given."""
    from pvp_hitl.config import RunConfig, set_key

    data = RunConfig.load(args.config).to_dict() if args.config else RunConfig().to_dict()
    for key, dotted in CONFIG_FLAGS:
        value = getattr(args, key)
        if value is not None:
            set_key(data, dotted, value)
    for item in args.set:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ValueError(f"--set takes KEY=VALUE, got {item!r}")
        set_key(data, key.strip(), toml_value(value.strip()))
    if args.no_progress:
        set_key(data, "run.progress", False)
    return RunConfig.from_dict(data)


def main(argv: list[str]) -> int:
    """Train a run, or resume one; the summary as JSON (exit 1 when the bound monitor stopped it)."""
    from pvp_hitl.run.bound_monitor import STOPPED_BY
    from pvp_hitl.run.signals import Interrupted, exit_status, interrupted
    from pvp_hitl.run.trainer import NonFiniteLoss, resume, train
    from pvp_hitl.validation import validate_config

    p = parser()
    args = p.parse_args(argv)
    run_dir = args.resume or args.out
    again = f"pvp-hitl train --resume {shlex.quote(str(run_dir))}"
    try:
        if args.resume:
            changing = [f"--{k.replace('_', '-')}" for k, _ in CONFIG_FLAGS if k != "steps" and getattr(args, k)
                        is not None] + (["--config"] if args.config else []) + (["--set"] if args.set else []) + \
                       (["--out"] if args.out else [])
            if changing:
                raise ValueError(f"--resume continues a run with its own config.toml; {', '.join(changing)} would "
                                 "change it (only --steps, to extend the run, and --no-progress are accepted)")
            summary = resume(args.resume, steps=args.steps, allow_edited=args.allow_edited)
        else:
            if not args.out:
                p.error("--out DIR is required (or --resume DIR)")
            if args.allow_edited:
                p.error("--allow-edited goes with --resume DIR (a new run has no files to check)")
            cfg = validate_config(config_from_args(args))  # before any work or any file
            summary = train(cfg, args.out)
    except (ValueError, NonFiniteLoss, RuntimeError, OSError, MemoryError) as err:  # disk full, memory, ...
        return fail("train", err, args.resume or args.out)
    except (KeyboardInterrupt, Interrupted) as err:
        has_ckpt = run_dir is not None and (Path(run_dir) / "checkpoint.pt").exists()
        return stopped_at_once("train", err, f"resume from its last checkpoint with: {again}" if has_ckpt else
                                f"no checkpoint was written in {run_dir}")
    if not interrupted(summary):
        print(json.dumps(summary, indent=2))
    if summary.get("stopped_by") in PERSON_STOPS:  # Esc, the close button, a lost display or window
        how = summary["stopped_by"]
        print(f"pvp-hitl train: stopped at step {summary['total_steps']}: {PERSON_STOPS[how]}; checkpoint and "
              f"summary.json (\"stopped_by\": \"{how}\") written in {run_dir}; resume with: {again}", file=sys.stderr)
        return 0 if how in ("human", "window_closed") else 1
    if interrupted(summary):
        print(f"pvp-hitl train: stopped by {summary['stopped_by']} at step {summary['total_steps']}; checkpoint and "
              f"summary.json written in {run_dir}; resume with: {again}", file=sys.stderr)
        return exit_status(summary["stopped_by"])
    if summary.get("stopped_by") == STOPPED_BY:
        at = summary["bound_monitor"]["decided_at"]["tight"]
        print(f"pvp-hitl train: stopped by the bound monitor at step {summary['total_steps']}: the tight verdict "
              f"became 'violated' at episode {at} of the monitor ({Path(run_dir) / 'bound_monitor.csv'}); checkpoint "
              f"and summary.json written; {again} trains on to the run's steps", file=sys.stderr)
        return 1
    return 0
