"""The ``pvp-hitl`` command line: ``rollout``, ``train``, ``bound``, ``fit-human``, ``sweep``, ``report``.

Every subcommand's arguments are declared here; the work is done by the library functions they call
(``bound`` is :mod:`analysis.cli`, whose package does not import pvp_hitl).
"""

from __future__ import annotations

import argparse
import errno
import json
import re
import shlex
import sys
import warnings
from collections.abc import Callable
from pathlib import Path

from human_models.params import PARAMS

_HUMAN_FLAGS = [(spec.name, f"human.{spec.name}") for spec in PARAMS]


def _add_human_flags(p: argparse.ArgumentParser) -> None:
    """The simulated human's flags, generated from :data:`~human_models.params.PARAMS`: one per
    :class:`~human_models.params.HumanParams` field (default: the config's, else the field's default)."""
    g = p.add_argument_group("simulated human (docs/design.md, \"The human model\")")
    for spec in PARAMS:
        g.add_argument(spec.flag, **spec.flag_kwargs())


def _human_from_flags(args: argparse.Namespace) -> dict:
    """The human parameters given as flags."""
    return {name: getattr(args, name) for name, _ in _HUMAN_FLAGS if getattr(args, name) is not None}


# -- errors: one line on stderr, exit 2 ---------------------------------------------------------------
_RESERVE: bytearray | None = bytearray(1 << 22)  # freed on out of memory, so that the one line can be printed
_NO_MEMORY = re.compile(r"failed to map segment|cannot allocate memory|can't allocate memory|bad_alloc", re.IGNORECASE)


def _out_of_memory(err: BaseException) -> bool:
    return isinstance(err, MemoryError) or type(err).__name__ == "OutOfMemoryError" or (
        isinstance(err, RuntimeError) and bool(_NO_MEMORY.search(str(err))))


def describe(err: BaseException) -> str:
    """An error as one line that names what and where: an OSError's reason and file, out of memory as such."""
    text = re.sub(r"\x1b\[[0-9;]*[A-Za-z]", "", str(err)).strip()
    first = text.splitlines()[0] if text else ""
    if _out_of_memory(err):
        return "out of memory" + (f" ({first})" if first else "")
    memory = " (too little memory to load it?)" if _NO_MEMORY.search(text) else ""
    if isinstance(err, ImportError):
        name = err.name if err.name and not err.name.startswith("_") else "a module"
        return f"cannot import {name} ({first}){memory}"
    if isinstance(err, OSError) and err.strerror:
        return f"{errno.errorcode.get(err.errno or 0, 'OSError')}: {err.strerror} ({err.filename or '?'})"
    return (first or type(err).__name__) + memory


def fail(command: str, err: BaseException, run_dir: str | None = None) -> int:
    """The one way a subcommand reports an error: one line on stderr, exit status 2. For a resource error (disk,
    memory) of a run, it says whether the run's last checkpoint is kept and how to resume from it."""
    global _RESERVE
    resource = isinstance(err, OSError | MemoryError | ImportError) or _out_of_memory(err)
    if resource:
        _RESERVE = None
    where = ""
    if run_dir is not None and resource:
        where = (f"; the last checkpoint is kept: pvp-hitl train --resume {run_dir}"
                 if (Path(run_dir) / "checkpoint.pt").exists() else f"; no checkpoint was written in {run_dir} yet")
    print(f"pvp-hitl {command}: error: {describe(err)}{where}", file=sys.stderr)
    return 2


def _run_dir(argv: list[str]) -> str | None:
    """The run directory a ``train`` command line writes (``--resume DIR`` or ``--out DIR``), for :func:`fail`."""
    for i, arg in enumerate(argv):
        for flag in ("--resume", "--out"):
            if arg == flag and i + 1 < len(argv):
                return argv[i + 1]
            if arg.startswith(flag + "="):
                return arg.split("=", 1)[1]
    return None


# -- rollout ----------------------------------------------------------------------------------------
def _rollout_parser() -> argparse.ArgumentParser:
    from pvp_hitl.envs.rollout import NOVICES

    p = argparse.ArgumentParser(prog="pvp-hitl rollout", description=_rollout.__doc__)
    p.add_argument("--task", default="minigrid-empty", help="a registered task id (default minigrid-empty)")
    p.add_argument("--novice", default="random", choices=NOVICES,
                   help="the fixed novice whose proposals the human judges (default random)")
    p.add_argument("--steps", type=int, default=5000, help="environment steps to roll out (default 5000)")
    p.add_argument("--seed", type=int, default=0, help="seeds the task, the novice and the human (default 0)")
    _add_human_flags(p)
    return p


def _rollout(argv: list[str]) -> int:
    """Roll out a fixed novice (random, biased or the expert) with a simulated human."""
    from pvp_hitl.envs.rollout import rollout_totals

    p = _rollout_parser()
    args = p.parse_args(argv)
    if args.steps <= 0:
        p.error(f"--steps must be positive, got {args.steps}")
    try:
        totals = rollout_totals(args.task, human=_human_from_flags(args), novice=args.novice, steps=args.steps,
                                seed=args.seed, progress=True)
    except ValueError as err:
        return fail("rollout", err)
    print(json.dumps(totals, indent=2))
    return 0


# -- train ------------------------------------------------------------------------------------------
_CONFIG_FLAGS = [("task", "task"), ("algo", "algo"), ("steps", "steps"), ("seed", "seed"), ("human", "human.kind"),
                 ("human_rate", "human.rate"), *_HUMAN_FLAGS, ("eval_every", "eval.every"),
                 ("eval_episodes", "eval.episodes"), ("tensorboard", "run.tensorboard"),
                 ("monitor_bound", "run.monitor_bound")]


def _train_parser() -> argparse.ArgumentParser:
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
    _add_human_flags(p)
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


def _toml_value(text: str):
    import tomllib

    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text  # a bare word: a string


def config_from_args(args: argparse.Namespace):
    """The RunConfig of ``--config`` (or the defaults) with the flags and ``--set`` values given."""
    from pvp_hitl.config import RunConfig, set_key

    data = RunConfig.load(args.config).to_dict() if args.config else RunConfig().to_dict()
    for key, dotted in _CONFIG_FLAGS:
        value = getattr(args, key)
        if value is not None:
            set_key(data, dotted, value)
    for item in args.set:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ValueError(f"--set takes KEY=VALUE, got {item!r}")
        set_key(data, key.strip(), _toml_value(value.strip()))
    if args.no_progress:
        set_key(data, "run.progress", False)
    return RunConfig.from_dict(data)


def _stopped_at_once(command: str, err: BaseException, then: str) -> int:
    """One line for a command that a signal stopped at once (no state saved by the stop itself)."""
    from pvp_hitl.run.signals import exit_status

    name = getattr(err, "name", "SIGINT")  # KeyboardInterrupt: SIGINT
    print(f"pvp-hitl {command}: stopped at once by {name}; {then}", file=sys.stderr)
    return exit_status(name)


PERSON_STOPS = {"human": "the person pressed Esc", "window_closed": "the person closed the window",
                "window_destroyed": "the window was destroyed", "display_lost": "the display was lost"}


def _train(argv: list[str]) -> int:
    from pvp_hitl.run.bound_monitor import STOPPED_BY
    from pvp_hitl.run.signals import Interrupted, exit_status, interrupted
    from pvp_hitl.run.trainer import NonFiniteLoss, resume, train
    from pvp_hitl.validation import validate_config

    p = _train_parser()
    args = p.parse_args(argv)
    run_dir = args.resume or args.out
    again = f"pvp-hitl train --resume {shlex.quote(str(run_dir))}"
    try:
        if args.resume:
            changing = [f"--{k.replace('_', '-')}" for k, _ in _CONFIG_FLAGS if k != "steps" and getattr(args, k)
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
        return _stopped_at_once("train", err, f"resume from its last checkpoint with: {again}" if has_ckpt else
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


# -- eval -------------------------------------------------------------------------------------------
def _eval(argv: list[str]) -> int:
    """Evaluate a saved policy: metrics on test or validation seeds, optionally with a human and a video."""
    from pvp_hitl.run.eval_cli import evaluate_run

    p = argparse.ArgumentParser(prog="pvp-hitl eval", description=_eval.__doc__,
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("run", help="a run directory")
    p.add_argument("--which", choices=["final", "best"], default="final", help="weights.pt or best.pt")
    p.add_argument("--episodes", type=int, default=20, help="episodes to play")
    p.add_argument("--seeds", choices=["test", "val"], default="test", help="the task's seed split")
    p.add_argument("--human", choices=["none", "simulated", "keyboard", "gamepad"], default="none",
                   help="who shares control while evaluating (none: the novice alone)")
    p.add_argument("--video", metavar="OUT.mp4", help="also write an MP4 of the episodes, takeovers marked "
                                                      "(needs the video extra: imageio[ffmpeg])")
    p.add_argument("--allow-edited", action="store_true", help="evaluate, with a warning, a run whose config.toml "
                   "or weights differ from what it recorded (summary.json, or its checkpoint)")
    args = p.parse_args(argv)
    try:
        result = evaluate_run(args.run, which=args.which, episodes=args.episodes, seeds=args.seeds,
                              human=args.human, video=args.video, allow_edited=args.allow_edited)
    except (ValueError, RuntimeError, OSError) as err:
        return fail("eval", err)
    print(json.dumps(result, indent=2))
    if result.get("stopped_by"):
        print(f"pvp-hitl eval: stopped after {result['episodes']} of {args.episodes} episodes: "
              f"{PERSON_STOPS.get(result['stopped_by'], result['stopped_by'])}; the metrics are of those episodes",
              file=sys.stderr)
        return 0 if result["stopped_by"] in ("human", "window_closed") else 1
    return 0


# -- export ---------------------------------------------------------------------------------------
def _export(argv: list[str]) -> int:
    """Export a run (trained with run.log_observations = true) as a dataset."""
    p = argparse.ArgumentParser(prog="pvp-hitl export", description=_export.__doc__)
    p.add_argument("run", help="a run directory")
    p.add_argument("--format", choices=["minari"], default="minari", help="the dataset format (default minari)")
    p.add_argument("--out", required=True, help="the directory the dataset is written under")
    p.add_argument("--id", help="the dataset id (default pvp_hitl/<task>/<run>-v0)")
    args = p.parse_args(argv)
    from pvp_hitl.run.export import export_minari

    try:
        dataset = export_minari(args.run, args.out, dataset_id=args.id)
    except (ValueError, RuntimeError, OSError) as err:
        return fail("export", err)
    print(f"{dataset.spec.dataset_id}: {dataset.total_episodes} episodes, {dataset.total_steps} steps in {args.out}")
    return 0


# -- sweep and report -------------------------------------------------------------------------------
def _sweep(argv: list[str]) -> int:
    from pvp_hitl.run.signals import Interrupted, Stopped
    from pvp_hitl.sweeps.driver import run
    from pvp_hitl.sweeps.index import STATUSES
    from pvp_hitl.sweeps.spec import expand

    p = argparse.ArgumentParser(prog="pvp-hitl sweep", description="Run a grid of runs from a TOML spec.")
    p.add_argument("spec", help="the sweep spec (TOML)")
    p.add_argument("--out", required=True, help="the sweep directory")
    p.add_argument("--backend", choices=["local", "ray"], default="local")
    p.add_argument("--workers", type=int, help="parallel runs (default: the CPUs)")
    p.add_argument("--address", help="a Ray cluster to join (host:port, ray://host:port, auto)")
    p.add_argument("--retry-failed", action="store_true", help="run failed runs again")
    p.add_argument("--batch", type=int, metavar="K", help="train up to K compatible runs (seeds, human parameters) "
                   "together in one process, their networks stacked (default: the spec's batch, else 1)")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--dry-run", action="store_true", help="list the runs and exit")
    args = p.parse_args(argv)
    try:
        if args.dry_run:
            for r in expand(args.spec):
                print(r.id)
            return 0
        df = run(args.spec, args.out, backend=args.backend, workers=args.workers, address=args.address,
                 retry_failed=args.retry_failed, progress=not args.no_progress, batch=args.batch)
    except (ValueError, RuntimeError, OSError) as err:  # a spec, an --out that is a file or read-only, a full disk
        return fail("sweep", err)
    except Stopped as stop:
        print(f"pvp-hitl sweep: stopped by {stop.name}: {stop}; resume with: pvp-hitl sweep {shlex.join(argv)}",
              file=sys.stderr)
        return stop.exit_status
    except (KeyboardInterrupt, Interrupted) as err:
        return _stopped_at_once("sweep", err, "its runs resume from their last checkpoints with: pvp-hitl sweep "
                                + shlex.join(argv))
    counts = df["status"].value_counts().to_dict()
    print(f"{len(df)} runs: " + ", ".join(f"{counts.get(s, 0)} {s}" for s in STATUSES) + f"; index {args.out}")
    for _, row in df[df["status"] == "failed"].iterrows():
        last = (row["error"] or "").strip().splitlines()
        print(f"  failed {row['id']}: {last[-1] if last else '?'}", file=sys.stderr)
    return 0 if counts.get("failed", 0) == 0 else 1


def _report(argv: list[str]) -> int:
    from pvp_hitl.sweeps.report import report

    p = argparse.ArgumentParser(prog="pvp-hitl report", description="Aggregate a sweep over seeds.")
    p.add_argument("dir", help="the sweep directory (with index.sqlite)")
    p.add_argument("--plot", action="store_true", help="also draw the standard figures into DIR/plots/")
    p.add_argument("--allow-edited", action="store_true", help="include, with a warning, runs whose files differ "
                                                               "from what their summary.json sealed")
    args = p.parse_args(argv)
    try:
        table = report(args.dir, plot=args.plot, allow_edited=args.allow_edited)
    except (ValueError, OSError) as err:
        return fail("report", err)
    print((Path(args.dir) / "report.md").read_text())
    print(f"{len(table)} configurations; wrote {Path(args.dir) / 'report.csv'}")
    return 0


def _checkpoint_record(out: Path) -> dict | None:
    from pvp_hitl.run.verify import checkpoint_record  # torch, only for a run without a sealed summary

    return checkpoint_record(out)


def _bound(argv: list[str]) -> int:
    from analysis.cli import bound_main

    return bound_main(argv, checkpoint_record=_checkpoint_record)


def _fit_human(argv: list[str]) -> int:
    from analysis.fit_human import fit_human_main

    return fit_human_main(argv)


COMMANDS: dict[str, tuple[Callable[[list[str]], int], str]] = {
    "rollout": (_rollout, "roll out a fixed novice with a simulated human"),
    "train": (_train, "train a learner with a human in the loop"),
    "eval": (_eval, "evaluate a saved policy (metrics, optionally with a human and a video)"),
    "export": (_export, "export a run as a Minari dataset"),
    "bound": (_bound, "check the intent-violation bound on run directories"),
    "fit-human": (_fit_human, "fit the simulated human's [human] table to run logs (TOML for train --config)"),
    "sweep": (_sweep, "run a grid of runs from a TOML spec (local pool or Ray), resumable"),
    "report": (_report, "aggregate a sweep over seeds: report.csv, report.md, plots"),
}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "--version":
        from pvp_hitl import __version__

        print(f"pvp-hitl {__version__}")
        return 0
    if not argv or argv[0] in ("-h", "--help"):  # asked for: stdout, exit 0; a bare call is a usage error: stderr, 2
        out = sys.stdout if argv else sys.stderr
        print("usage: pvp-hitl [--version] COMMAND [ARGS]   (pvp-hitl COMMAND --help for a command's flags)"
              "\n\ncommands:", file=out)
        for name, (_, help_text) in COMMANDS.items():
            print(f"  {name:10s} {help_text}", file=out)
        return 0 if argv else 2
    if argv[0] not in COMMANDS:
        print(f"pvp-hitl: unknown command {argv[0]!r}; known: {', '.join(COMMANDS)}", file=sys.stderr)
        return 2
    warnings.filterwarnings("ignore", message="tqdm:disabling monitor support")  # no thread to spare: no matter
    from pvp_hitl.run.signals import Interrupted, raise_on_sigterm  # torch-free

    try:  # what escapes a command (importing torch with too little memory, ...) is one line too
        from pvp_hitl.run.threads import one_thread

        with one_thread(), raise_on_sigterm():  # the command's runs, evaluations and sweeps: small networks
            return COMMANDS[argv[0]][0](argv[1:])
    except (KeyboardInterrupt, Interrupted) as err:  # a command without state to save: one line, no traceback
        return _stopped_at_once(argv[0], err, "nothing to resume")
    except (MemoryError, ImportError, OSError) as err:
        return fail(argv[0], err, _run_dir(argv[1:]) if argv[0] == "train" else None)
    except RuntimeError as err:
        if not _out_of_memory(err):
            raise
        return fail(argv[0], err, _run_dir(argv[1:]) if argv[0] == "train" else None)


if __name__ == "__main__":
    # `python -m pvp_hitl.cli` puts the current directory first on sys.path: drop it (unless it is the source
    # checkout holding pvp_hitl), so that no file of a run directory (a `minigrid.py`) can be imported
    if sys.path and Path(sys.path[0] or ".").resolve() != Path(__file__).resolve().parents[1]:
        del sys.path[0]
    sys.exit(main())
