"""The imperfect-human study of issue 31, stage by stage through the sweep engine (resumable).

    python paper_figures/studies/human_study.py highway --out DIR [--stages 0 1 2 ...] [--dry-run]
    python paper_figures/studies/human_study.py minigrid --out DIR
    python paper_figures/studies/human_study.py highway --out DIR --status   # how far each stage is
    python paper_figures/studies/human_study.py highway --out DIR --stages 4 5 --algos iwr   # one learner first

Each stage is one sweep per human setting into the same directory ``DIR`` (one run directory per run
under ``DIR/runs/``, finished runs skipped, unfinished ones resumed), so the most informative runs come
first: on highway PVP and HG-DAgger at seed 0 across every human, then seeds 1 and 2, then IWR and HACO,
then the no-human TD3 reference, then a second value of each axis that has one (``SECOND``: ε 0.5, κ 0.8,
delay 6, σ 0.6, lapses of 50, fatigue to κ 0.8) for PVP, HG-DAgger and IWR. Run it from a git worktree at
a fixed commit (``README.md`` here) so that refactoring main never changes the code under a running study;
every stage appends the commit, the CPU and the time to ``DIR/README.txt``.
"""

from __future__ import annotations

import argparse
import datetime
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

# human settings: the [human] keys that differ from the perfect human (discrete tasks: no sigma, profile, brake)
HUMANS: dict[str, dict] = {
    "perfect": {},
    "eps0.3": {"human.epsilon": 0.3},
    "kappa0.5": {"human.kappa": 0.5},
    "delay3": {"human.delay": 3},
    "sigma0.3": {"human.action_noise": "gaussian", "human.action_sigma": 0.3},
    "lapse20-kappa0.3": {"human.kappa": 0.3, "human.lapse_length": 20},
    "nobrake": {"human.no_brake": True},
    "fatigue-kappa0-0.5": {"human.kappa_end": 0.5},
    "keyboard": {"human.profile": "keyboard"},
}
# a second value per axis that has one (issue 31: "where the budget allows"), run after the first values
SECOND: dict[str, dict] = {
    "eps0.5": {"human.epsilon": 0.5},
    "kappa0.8": {"human.kappa": 0.8},
    "delay6": {"human.delay": 6},
    "sigma0.6": {"human.action_noise": "gaussian", "human.action_sigma": 0.6},
    "lapse50-kappa0.3": {"human.kappa": 0.3, "human.lapse_length": 50},
    "fatigue-kappa0-0.8": {"human.kappa_end": 0.8},
}
CONTINUOUS_ONLY = ("sigma0.3", "nobrake", "keyboard", "sigma0.6")
BC_HUMANS = ("perfect", "eps0.3")  # the humans whose demonstrations differ

STUDIES = {
    "highway": {
        "base": {"task": "highway", "steps": 30_000, "eval": {"every": 15_000, "episodes": 50}},
        "humans": list(HUMANS),
        "stages": [(["pvp", "hg-dagger"], [0]), (["pvp", "hg-dagger"], [1]), (["pvp", "hg-dagger"], [2]),
                   (["iwr", "haco"], [0]), (["iwr", "haco"], [1]), (["iwr", "haco"], [2]), (["td3"], [0]),
                   *[(["pvp", "hg-dagger", "iwr"], [seed], "second") for seed in (0, 1, 2)]],
        # the value learners in fp32 on every CPU: learner.precision = "auto" gives them bf16 on an AVX-512-bf16 CPU
        # without AMX (this AMD EPYC), where the imitation learners stay fp32, and under eps 0.3 PVP's bf16 runs
        # reached 0.52 / 0.72 / 0.86 against fp32's 0.84 / 0.86 / 0.92 at seeds 0-2
        # (paper_figures/results/checks/highway-pvp-precision/): the bf16 runs are superseded
        "learner": {a: {"precision": "fp32"} for a in ("pvp", "haco", "td3")},
        "batch": 1,
    },
    "minigrid": {
        "base": {"task": "minigrid-fourroom", "steps": 2_000, "eval": {"every": 500, "episodes": 20}},
        # the imitation learners' passes over their data: the default 20 leaves the CNN under-trained on 2K steps
        # of four-room (perfect human, seed 0, final test success at 20 / 500 passes: HG-DAgger 0.03 / 1.00, IWR
        # 0.55 / 1.00, BC 0.00 / 1.00; paper_figures/results/checks/minigrid-imitation-epochs/): baselines take 500
        "learner": {"hg-dagger": {"round_epochs": 500}, "iwr": {"round_epochs": 500}, "bc": {"bc_epochs": 500}},
        "humans": [h for h in HUMANS if h not in CONTINUOUS_ONLY],
        "stages": [(["pvp", "hg-dagger"], [0, 1, 2, 3, 4]), (["iwr", "bc"], [0, 1, 2, 3, 4]),
                   (["pvp", "hg-dagger", "iwr"], [0, 1, 2, 3, 4], "second")],
        "batch": 5,
    },
}


def stage_specs(study: str, stage: int, only: list[str] | None = None) -> list[tuple[str, dict]]:
    """The sweep specs of one stage: one per human setting (the no-human TD3 stage: one spec); with
    ``only``, the stage's runs of those learners alone (the same run ids, so a later full pass skips them)."""
    s = STUDIES[study]
    algos, seeds, *which = s["stages"][stage]
    algos = [a for a in algos if only is None or a in only]
    if not algos:
        return []
    learner = s.get("learner", {})  # per-learner [learner] keys: each such learner gets its own spec
    if algos == ["td3"]:  # no human: the reference RL run
        base = {**s["base"], "learner": learner["td3"]} if "td3" in learner else s["base"]
        return [("none", {"base": base, "axes": {"seed": seeds, "algo": algos}})]
    humans = s["humans"] if not which else [h for h in SECOND if study != "minigrid" or h not in CONTINUOUS_ONLY]
    out = []
    for h in humans:  # BC learns from demonstrations: a takeover's miss, delay or fatigue never reaches it
        used = [a for a in algos if not (a == "bc" and h not in BC_HUMANS)]
        human = {k: [v] for k, v in {**HUMANS, **SECOND}[h].items()}
        plain = [a for a in used if a not in learner]
        if plain:
            out.append((h, {"batch": s["batch"], "base": s["base"], "axes": {**human, "seed": seeds, "algo": plain}}))
        for a in (a for a in used if a in learner):  # one spec per learner with its own [learner] keys
            base = {**s["base"], "learner": learner[a]}
            axes = {**human, "seed": seeds, "algo": [a]}
            out.append((f"{h} ({a})", {"batch": s["batch"], "base": base, "axes": axes}))
    return out


def all_specs(studies: list[str] | None = None) -> list[dict]:
    """Every sweep spec of the plan (all stages of ``studies``, default all): what the study asks for."""
    return [spec for study in studies or sorted(STUDIES) for stage in range(len(STUDIES[study]["stages"]))
            for _, spec in stage_specs(study, stage)]


def record(out: Path, text: str) -> None:
    """A line in ``out/README.txt``: the time, the code's commit (``(dirty)`` when the tree differs) and the CPU
    (:func:`runlog.cpu.cpu_model`), then ``text``."""
    from runlog.cpu import cpu_model

    git = ["git", "-C", str(ROOT)]
    commit = subprocess.run([*git, "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
    dirty = subprocess.run([*git, "status", "--porcelain", "--untracked-files=no"],
                           capture_output=True, text=True).stdout.strip()
    cpu = cpu_model()
    now = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
    with open(out / "README.txt", "a") as f:
        f.write(f"{now} code {commit}{' (dirty)' if dirty else ''} cpu {cpu!r}: {text}\n")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("study", choices=sorted(STUDIES))
    parser.add_argument("--out", required=True)
    parser.add_argument("--stages", type=int, nargs="*", help="stage numbers (default: all, in order)")
    parser.add_argument("--algos", nargs="+", help="only these learners' runs of the stages (default: all)")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--dry-run", action="store_true", help="list the specs and run ids, run nothing")
    parser.add_argument("--status", action="store_true", help="how far each stage is in --out, run nothing")
    args = parser.parse_args(argv)
    stages = args.stages if args.stages else range(len(STUDIES[args.study]["stages"]))
    known = sorted({a for algos, *_ in STUDIES[args.study]["stages"] for a in algos})
    if bad := [a for a in args.algos or [] if a not in known]:
        parser.error(f"--algos {' '.join(bad)}: not a learner of the {args.study} study ({', '.join(known)})")
    named = [(f"stage {stage}, human {human}", spec)
             for stage in stages for human, spec in stage_specs(args.study, stage, args.algos)]
    run_specs(named, Path(args.out), args.workers, args.dry_run, args.status)
    return 0


def stage_status(runs: list, out: Path) -> str:
    """How far the sweep runs ``runs`` (:func:`pvp_hitl.sweeps.spec.expand`'s) are in the study directory
    ``out``: counts of done, failed, started (the index says running: it cannot tell a running run from one
    whose process has gone), stopped (pending with logged steps: a stopped or interrupted run, resumed by the
    next invocation) and not started, each started or stopped run with its logged steps (its ``steps.csv``
    rows) of its budget."""
    from pvp_hitl.run.rundir import logged_rows
    from pvp_hitl.sweeps.index import Index

    ids = [r.id for r in runs]
    rows: dict = {}
    if (out / "index.sqlite").exists():
        index = Index(out / "index.sqlite", readonly=True)
        rows = index.rows(ids)
        index.close()
    logged = {r.id: logged_rows(out / "runs" / r.id).get("steps.csv", 0) if (out / "runs" / r.id).is_dir() else 0
              for r in runs}
    status = {i: rows[i]["status"] if i in rows else "pending" for i in ids}
    status = {i: "stopped" if v == "pending" and logged[i] else v for i, v in status.items()}
    parts = [f"{sum(v == k for v in status.values())} {k}" for k in ("done", "failed")]
    for state, name in (("running", "started"), ("stopped", "stopped")):
        these = [r for r in runs if status[r.id] == state]
        steps = ", ".join(f"{logged[r.id]}/{r.config['steps']}" for r in these)
        parts.append(f"{len(these)} {name}" + (f" (steps {steps})" if these else ""))
    parts.append(f"{sum(v == 'pending' for v in status.values())} not started")
    return ", ".join(parts)


def run_specs(named: list[tuple[str, dict]], out: Path, workers: int, dry_run: bool = False,
              status: bool = False) -> None:
    """Each (label, sweep spec) in turn through the sweep engine into ``out`` (its start recorded in
    ``out/README.txt``); with ``dry_run``, print each label's run ids instead; with ``status``, print how
    far each label's runs are in ``out`` (:func:`stage_status`)."""
    from pvp_hitl.sweeps import driver
    from pvp_hitl.sweeps.spec import expand

    for label, spec in named:
        runs = expand(spec)
        ids = [r.id for r in runs]
        if status:
            print(f"{label}: {stage_status(runs, out)}")
            continue
        if dry_run:
            print(f"{label}: " + " ".join(ids))
            continue
        out.mkdir(parents=True, exist_ok=True)
        record(out, f"{label}: {len(ids)} runs ({', '.join(ids)})")
        try:
            driver.run(spec, out, workers=workers, progress=False)
        except RuntimeError as err:  # another driver holds the directory: the line above did not start
            record(out, f"{label}: not started ({err})")
            raise


if __name__ == "__main__":
    raise SystemExit(main())
