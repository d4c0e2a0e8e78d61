"""The ``pvp-hitl`` command line: the dispatch to the subcommands, and the one way they report an error.

``pvp-hitl COMMAND ARGS``: an ``argparse`` parser with one subparser per command (:data:`COMMANDS`), which
hands the rest of the line to the command's own ``main(argv)``, imported only when that command runs
(``bound`` and ``fit-human`` are :mod:`analysis`'s, which imports neither torch nor pvp_hitl; the others are
:mod:`pvp_hitl.commands`). argparse writes usage errors (no command, an unknown one) to stderr with exit 2,
and ``--help`` to stdout. :func:`fail` is every command's error: one line on stderr, exit 2.
"""

from __future__ import annotations

import argparse
import errno
import importlib
import re
import sys
import warnings
from collections.abc import Callable
from pathlib import Path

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


def stopped_at_once(command: str, err: BaseException, then: str) -> int:
    """One line for a command that a signal stopped at once (no state saved by the stop itself)."""
    from pvp_hitl.run.signals import exit_status

    name = getattr(err, "name", "SIGINT")  # KeyboardInterrupt: SIGINT
    print(f"pvp-hitl {command}: stopped at once by {name}; {then}", file=sys.stderr)
    return exit_status(name)


def _checkpoint_record(out: Path) -> dict | None:
    from pvp_hitl.run.verify import checkpoint_record  # torch, only for a run without a sealed summary

    return checkpoint_record(out)


def _bound(argv: list[str]) -> int:
    from analysis.cli import bound_main

    return bound_main(argv, checkpoint_record=_checkpoint_record)


def _fit_human(argv: list[str]) -> int:
    from analysis.fit_human import fit_human_main

    return fit_human_main(argv)


def _lazy(module: str, name: str) -> Callable[[list[str]], int]:
    """The command ``module.name(argv)``, imported when it runs (``pvp-hitl bound`` loads no torch)."""
    def command(argv: list[str]) -> int:
        return getattr(importlib.import_module(module), name)(argv)

    return command


COMMANDS: dict[str, tuple[Callable[[list[str]], int], str]] = {
    "rollout": (_lazy("pvp_hitl.commands.rollout", "main"), "roll out a fixed novice with a simulated human"),
    "train": (_lazy("pvp_hitl.commands.train", "main"), "train a learner with a human in the loop"),
    "eval": (_lazy("pvp_hitl.commands.evaluate", "eval_main"),
             "evaluate a saved policy (metrics, optionally with a human and a video)"),
    "export": (_lazy("pvp_hitl.commands.evaluate", "export_main"), "export a run as a Minari dataset"),
    "reproduce": (_lazy("pvp_hitl.commands.reproduce", "main"),
                  "make a finished run again from its config.toml and compare it bit for bit"),
    "bound": (_bound, "check the intent-violation bound on run directories"),
    "fit-human": (_fit_human, "fit the simulated human's [human] table to run logs (TOML for train --config)"),
    "sweep": (_lazy("pvp_hitl.commands.sweep", "sweep_main"),
              "run a grid of runs from a TOML spec (local pool or Ray), resumable"),
    "report": (_lazy("pvp_hitl.commands.sweep", "report_main"),
               "aggregate a sweep over seeds: report.csv, report.md, plots"),
}


def parser() -> argparse.ArgumentParser:
    """The top-level parser: ``--version``, ``--help`` and one subparser per command, which takes the rest of
    the line verbatim (``prefix_chars`` no flag uses) for the command's own parser."""
    from pvp_hitl import __version__

    p = argparse.ArgumentParser(prog="pvp-hitl", epilog="pvp-hitl COMMAND --help: a command's flags")
    p.add_argument("--version", action="version", version=f"pvp-hitl {__version__}")
    sub = p.add_subparsers(dest="command", required=True, title="commands")
    for name, (_, help_text) in COMMANDS.items():
        sub.add_parser(name, help=help_text, add_help=False, prefix_chars="\0").add_argument(
            "args", nargs=argparse.REMAINDER)
    return p


def main(argv: list[str] | None = None) -> int:
    """``pvp-hitl ARGV``: the exit status of the command (2 for a usage error, argparse's message on stderr)."""
    try:
        args = parser().parse_args(sys.argv[1:] if argv is None else argv)
    except SystemExit as done:  # --help, --version (0) or a usage error (2)
        return int(done.code or 0)
    warnings.filterwarnings("ignore", message="tqdm:disabling monitor support")  # no thread to spare: no matter
    from pvp_hitl.run.signals import Interrupted, raise_on_sigterm  # torch-free

    name, rest = args.command, args.args
    run_dir = _run_dir(rest) if name == "train" else None
    try:  # what escapes a command (importing torch with too little memory, ...) is one line too
        from pvp_hitl.run.threads import one_thread

        with one_thread(), raise_on_sigterm():  # the command's runs, evaluations and sweeps: small networks
            return COMMANDS[name][0](rest)
    except (KeyboardInterrupt, Interrupted) as err:  # a command without state to save: one line, no traceback
        return stopped_at_once(name, err, "nothing to resume")
    except (MemoryError, ImportError, OSError) as err:
        return fail(name, err, run_dir)
    except RuntimeError as err:
        if not _out_of_memory(err):
            raise
        return fail(name, err, run_dir)


if __name__ == "__main__":
    # `python -m pvp_hitl.cli` puts the current directory first on sys.path: drop it (unless it is the source
    # checkout holding pvp_hitl), so that no file of a run directory (a `minigrid.py`) can be imported
    if sys.path and Path(sys.path[0] or ".").resolve() != Path(__file__).resolve().parents[1]:
        del sys.path[0]
    sys.exit(main())
