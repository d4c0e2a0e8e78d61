"""A study's finished runs between its working directory and the committed results, both ways.

    python paper_figures/studies/collect.py highway STUDY_DIR RESULTS_DIR           # study -> results
    python paper_figures/studies/collect.py highway DIR_A DIR_B RESULTS_DIR         # two directories of one study
    python paper_figures/studies/collect.py metadrive STUDY_DIR RESULTS_DIR --adopt # results -> study
    python paper_figures/studies/collect.py highway STUDY_DIR RESULTS_DIR --regenerate SCRATCH  # lost logs back

A study's working directory (``--out`` of ``human_study.py`` / ``metadrive_table1.py``) holds every run's
logs and checkpoints; what is committed holds the small files of each finished run: ``config.toml``,
``eval.csv``, ``summary.json``, ``human_share.csv`` (the human data over training, from its ``steps.csv``)
and, for PVP's learners, ``bound.json`` (``pvp-hitl bound`` on its ``steps.csv``); both are computed here
once. ``collect`` copies the plan's finished runs (those of the study's specs: a superseded run stays out)
and the study's ``README.txt`` into ``RESULTS_DIR``. ``--adopt`` copies the committed runs back into a
working directory that lacks them: the sweep driver adopts a run by its sealed ``summary.json``, so a study
whose working directory was lost (a new machine) goes on from its committed
evidence. What a lost directory held of an unfinished run is gone: that run starts again. An adopted run
has no ``steps.csv``; ``--regenerate`` makes it again (``pvp-hitl reproduce``) and puts the log back where
it is the run's own by its seal, so that what is computed from logs (``human_share.csv``) covers it.
"""

from __future__ import annotations

import argparse
import io
import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

SMALL_FILES = ("config.toml", "eval.csv", "summary.json")
BOUND = "bound.json"
SHARE = "human_share.csv"  # paper_figures.human_share.FILE, a run's human data over training
STUDIES = ("highway", "minigrid", "metadrive")


def plan(study: str) -> list:
    """Every run (:class:`pvp_hitl.sweeps.index.Run`) that the study ``study`` plans, over all its stages."""
    from paper_figures.studies import human_study, metadrive_table1
    from pvp_hitl.sweeps.spec import expand

    if study not in STUDIES:
        raise ValueError(f"unknown study {study!r}: one of {', '.join(STUDIES)}")
    specs = metadrive_table1.all_specs() if study == "metadrive" else human_study.all_specs([study])
    return [run for spec in specs for run in expand(spec)]


def finished(run_dir: Path) -> bool:
    """Whether ``run_dir`` holds a finished run: a summary that reads back sealed, not one a signal stopped."""
    from pvp_hitl.run.signals import interrupted
    from runlog.manifest import EditedRunError, read_summary

    if not (run_dir / "summary.json").is_file():
        return False
    try:
        return not interrupted(read_summary(run_dir / "summary.json"))
    except (EditedRunError, ValueError, OSError):
        return False


def _bound(run_dir: Path) -> bool:
    """Write ``run_dir/bound.json`` from its ``steps.csv`` unless it is there and newer; whether it now is."""
    from analysis.cli import bound_main

    current = _derived_is_current(run_dir, BOUND)
    if current is not None:
        return current
    bound = run_dir / BOUND
    log = io.StringIO()
    if bound_main([str(run_dir)], stdout=log, stderr=log) != 0:
        print(f"collect: {run_dir.name}: pvp-hitl bound failed: {log.getvalue().strip()}", file=sys.stderr)
    return bound.exists()


def _derived_is_current(run_dir: Path, name: str) -> bool | None:
    """Whether ``run_dir/name`` (computed from ``steps.csv``) is there and newer than the log; None when it
    is missing or older and the log is there to compute it from, False when neither is."""
    steps, derived = run_dir / "steps.csv", run_dir / name
    if derived.exists() and (not steps.exists() or derived.stat().st_mtime >= steps.stat().st_mtime):
        return True
    return None if steps.exists() else False


def _share(run_dir: Path) -> bool:
    """Write ``run_dir/human_share.csv`` from its ``steps.csv`` unless it is there and newer; whether it now is."""
    from paper_figures.human_share import run_share
    from runlog.atomic import write_text

    current = _derived_is_current(run_dir, SHARE)
    if current is not None:
        return current
    (run_dir / SHARE).unlink(missing_ok=True)  # older than the log: cut the log again
    write_text(run_dir / SHARE, run_share(run_dir).to_csv(index=False))
    return True


def collect(runs: list, study_dir: Path | list[Path], results_dir: Path, *, bound: bool = True
            ) -> dict[str, list[str]]:
    """Copy the finished runs of ``runs`` from ``study_dir/runs/`` into ``results_dir/runs/`` (their
    :data:`SMALL_FILES`, ``human_share.csv``, and ``bound.json`` for a PVP learner when ``bound``) and
    ``study_dir/README.txt``;
    returns the run ids ``copied`` (new or changed) and ``unfinished``.

    ``study_dir`` may be several working directories of one study (a stage run beside the main one on a
    second core): each run comes from the first that holds it finished, and ``README.txt`` is theirs
    joined, each after the first under a line naming its directory."""
    from runlog.atomic import write_text

    dirs = [study_dir] if isinstance(study_dir, Path) else list(study_dir)
    report: dict[str, list[str]] = {"copied": [], "unfinished": []}
    for run in runs:
        src = next((d / "runs" / run.id for d in dirs if finished(d / "runs" / run.id)), None)
        dst = results_dir / "runs" / run.id
        if src is None:
            report["unfinished"].append(run.id)
            continue
        names = list(SMALL_FILES)
        if bound and str(run.config.get("algo", "")).startswith("pvp") and _bound(src):
            names.append(BOUND)
        if _share(src):  # any learner: an RL baseline's log says the human never had control
            names.append(SHARE)
        changed = False
        for name in (n for n in names if (src / n).exists()):
            if not (dst / name).exists() or (dst / name).read_bytes() != (src / name).read_bytes():
                dst.mkdir(parents=True, exist_ok=True)
                shutil.copy2(src / name, dst / name)
                changed = True
        if changed:
            report["copied"].append(run.id)
    readmes = [(d, d / "README.txt") for d in dirs if (d / "README.txt").exists()]
    if readmes:
        text = "".join((f"\n# {d.name}/README.txt\n" if i else "") + r.read_text() for i, (d, r) in enumerate(readmes))
        results_dir.mkdir(parents=True, exist_ok=True)
        write_text(results_dir / "README.txt", text)
    return report


def adopt(runs: list, results_dir: Path, study_dir: Path) -> dict[str, list[str]]:
    """Copy each committed finished run of ``runs`` from ``results_dir/runs/`` into ``study_dir/runs/`` where
    the study directory has no such run yet (a run it holds, finished or not, is never overwritten), and the
    committed ``README.txt`` where it has none; returns the run ids ``adopted``, ``kept`` (already there) and
    ``missing`` (not committed)."""
    report: dict[str, list[str]] = {"adopted": [], "kept": [], "missing": []}
    for run in runs:
        src, dst = results_dir / "runs" / run.id, study_dir / "runs" / run.id
        if dst.exists():
            report["kept"].append(run.id)
        elif finished(src):
            shutil.copytree(src, dst)
            report["adopted"].append(run.id)
        else:
            report["missing"].append(run.id)
    if (results_dir / "README.txt").exists() and not (study_dir / "README.txt").exists():
        study_dir.mkdir(parents=True, exist_ok=True)
        shutil.copy2(results_dir / "README.txt", study_dir / "README.txt")
    return report


def regenerate(runs: list, study_dir: Path, scratch: Path) -> dict[str, list[str]]:
    """Get back the ``steps.csv`` of each finished run of ``runs`` in ``study_dir/runs/`` that lacks it (a run
    adopted from the committed results, or trained on another machine): make it again into ``scratch/<id>``
    (``pvp-hitl reproduce``; a stopped one goes on there) and, where its log has the SHA-256 the run's sealed
    summary names, copy it in (it is then the run's own log, bit for bit) and say so in ``README.txt`` at once.
    Returns the run ids ``regenerated``, ``differs`` (made again, not the same: left in ``scratch``),
    ``failed`` (an error, printed; the others go on) and ``complete`` (had it). A signal that stops a run
    stops the loop (``Stopped``): what was put back stays, and the next call goes on in ``scratch``."""
    from paper_figures.studies.human_study import record
    from pvp_hitl.commands.reproduce import make_again, original
    from pvp_hitl.run.signals import Stopped, interrupted
    from runlog.manifest import FILES

    report: dict[str, list[str]] = {"regenerated": [], "differs": [], "failed": [], "complete": []}
    for run in runs:
        run_dir = study_dir / "runs" / run.id
        if (run_dir / "steps.csv").exists():
            report["complete"].append(run.id)
            continue
        if not finished(run_dir):
            continue
        try:
            want = original(run_dir)[FILES]["steps.csv"]
            again, _ = make_again(run_dir, scratch / run.id)
        except (ValueError, RuntimeError, OSError) as err:  # an edited run, a non-finite loss, a full disk
            print(f"collect: {run.id}: not regenerated: {err}", file=sys.stderr, flush=True)
            report["failed"].append(run.id)
            continue
        if interrupted(again):
            raise Stopped(again["stopped_by"], f"{run.id} stopped at step {again['total_steps']} in {scratch}; "
                                               f"{len(report['regenerated'])} logs put back before it")
        same = again[FILES].get("steps.csv") == want
        if same:
            shutil.copy2(scratch / run.id / "steps.csv", run_dir / "steps.csv")
            record(study_dir, f"{run.id}: steps.csv regenerated by collect.py --regenerate (made again from its "
                              "config.toml, with the SHA-256 its sealed summary.json names)")
        report["regenerated" if same else "differs"].append(run.id)
        print(f"collect: {run.id}: steps.csv {'regenerated' if same else 'DIFFERS: not put back'}", flush=True)
    return report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("study", choices=STUDIES)
    parser.add_argument("study_dirs", type=Path, nargs="+", metavar="study_dir",
                        help="the study's working directory (its --out); several: each run from the first that has it")
    parser.add_argument("results_dir", type=Path, help="the committed directory (its runs/ and README.txt)")
    parser.add_argument("--adopt", action="store_true", help="copy the committed runs into the study directory")
    parser.add_argument("--regenerate", type=Path, metavar="SCRATCH", help="first make again each finished run "
                        "that lacks its steps.csv, into SCRATCH/<id>, and put back the log where it is the run's own")
    parser.add_argument("--no-bound", action="store_true", help="do not compute bound.json for PVP runs")
    args = parser.parse_args(argv)
    runs = plan(args.study)
    if args.adopt:
        if len(args.study_dirs) > 1:
            parser.error(f"--adopt fills one study directory, got {len(args.study_dirs)}")
        report = adopt(runs, args.results_dir, args.study_dirs[0])
    else:
        if missing := [str(d) for d in args.study_dirs if not d.is_dir()]:
            parser.error(f"study directory {missing[0]!r} does not exist")
        from pvp_hitl.run.signals import Stopped

        report = {}
        try:
            for study_dir in args.study_dirs if args.regenerate else []:  # first the lost logs, then the collection
                for what, ids in regenerate(runs, study_dir, args.regenerate).items():
                    report.setdefault(what, []).extend(ids)
        except Stopped as stop:
            print(f"collect: stopped by {stop.name}: {stop}; run the same command again to go on", file=sys.stderr)
            return stop.exit_status
        report |= collect(runs, args.study_dirs, args.results_dir, bound=not args.no_bound)
    print(", ".join(f"{len(ids)} {what}" for what, ids in report.items()) + f" of {len(runs)} planned runs")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
