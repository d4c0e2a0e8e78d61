"""Behaviour pinned: a few short runs end with the sealed summaries they ended with before (``bench/equivalence.py``'s
cases, whose fingerprints ``tests/fixtures/equivalence_seals.json`` keeps per CPU model).

A run's seal (``summary.json``'s ``sha256``, docs/design.md "Runs") covers its counters and evaluations and the
digests of ``steps.csv``, ``eval.csv``, ``config.toml``, ``weights.pt`` and ``best.pt``: any change of what a run
does changes it. Floating point differs between CPU families (docs/design.md, "Bit for bit"), so the seals are
kept per CPU model; on a CPU without recorded seals the runs are checked to be deterministic instead (the same
seal twice), and ``python bench/equivalence.py OUT.json`` records that CPU's (see the fixture's ``how``).
"""

import json
from pathlib import Path

import pytest

from pvp_hitl.config import RunConfig
from pvp_hitl.run.batched import Group
from pvp_hitl.run.trainer import train

FIXTURE = Path(__file__).resolve().parents[1] / "fixtures" / "equivalence_seals.json"
CASES = [("minigrid-empty", "pvp"), ("minigrid-empty", "hg-dagger"), ("highway", "pvp"), ("highway", "haco"),
         ("highway", "expert")]


def _cpu_model() -> str:
    for line in Path("/proc/cpuinfo").read_text().splitlines() if Path("/proc/cpuinfo").exists() else []:
        if line.startswith("model name"):
            return line.split(":", 1)[1].strip()
    return "unknown"


SEALS = json.loads(FIXTURE.read_text())["seals"].get(_cpu_model())


def _cfg(task: str, algo: str, seed: int = 0) -> RunConfig:
    """bench/equivalence.py's configuration: 300 steps, learning from step 100, one evaluation episode at the end."""
    return RunConfig.from_dict({"task": task, "algo": algo, "steps": 300, "seed": seed,
                                "learner": {"learning_starts": 100}, "eval": {"every": 0, "episodes": 1},
                                "run": {"progress": False}})


@pytest.mark.parametrize(("task", "algo"), CASES)
def test_a_short_run_seals_as_it_did_before(tmp_path, task, algo):
    seal = train(_cfg(task, algo), tmp_path / "run")["sha256"]
    if SEALS is None:  # no seals recorded on this CPU model: the run is at least deterministic
        assert train(_cfg(task, algo), tmp_path / "again")["sha256"] == seal
    else:
        assert seal == SEALS[f"{task}/{algo}"]


def test_a_batched_groups_runs_seal_as_their_single_runs_did_before(tmp_path):
    results = Group([_cfg("minigrid-empty", "pvp", seed) for seed in (0, 1)],
                    [tmp_path / "s0", tmp_path / "s1"]).run()
    seals = [r["sha256"] for r in results]  # a group's run seals as its single run (group size is unsealed)
    if SEALS is None:
        assert seals[0] == train(_cfg("minigrid-empty", "pvp"), tmp_path / "single")["sha256"]
    else:
        assert seals == [SEALS["minigrid-empty/pvp"], SEALS["batch4/minigrid-empty/pvp/s1"]]
