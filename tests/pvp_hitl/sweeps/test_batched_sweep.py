"""Sweeps with ``--batch K`` (docs/design.md, "The batched engine"): compatible runs are grouped, each
group runs in one worker, and every run ends exactly as in a sweep without batching."""

import json
import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest
import torch

from pvp_hitl.config import RunConfig
from pvp_hitl.run.trainer import TIMING_KEYS, train
from pvp_hitl.sweeps import driver
from pvp_hitl.sweeps.index import Run
from pvp_hitl.sweeps.spec import SpecError, expand
from tests.pvp_hitl.sweeps.sweep_index import index_rows

TINY = {
    "task": "minigrid-empty", "steps": 150,
    "learner": {"batch_size": 32, "learning_starts": 20, "gradient_steps": 1},
    "eval": {"every": 0, "episodes": 2},
    "run": {"progress": False, "checkpoint_every": 100},
}


def _spec(axes, batch=None, **base):
    spec = {"base": {**TINY, **base}, "axes": axes}
    return spec if batch is None else {**spec, "batch": batch}


def _same_files(a, b):
    pd.testing.assert_frame_equal(pd.read_csv(a / "steps.csv"), pd.read_csv(b / "steps.csv"))
    wa, wb = (torch.load(d / "weights.pt", weights_only=True) for d in (a, b))
    assert wa.keys() == wb.keys() and all(torch.equal(wa[k], wb[k]) for k in wa)
    sa, sb = (json.loads((d / "summary.json").read_text()) for d in (a, b))
    untimed = lambda s: {k: v for k, v in s.items() if k not in TIMING_KEYS}  # noqa: E731
    assert untimed(sa) == untimed(sb)


def test_runs_group_by_everything_but_seed_and_human_and_unstackable_algos_stay_alone():
    runs = expand(_spec({"algo": ["pvp", "dqn", "bc"], "human.epsilon": [0.0, 0.1], "seed": [0, 1]}))
    groups = driver.group_runs([(r, False) for r in runs], 3)
    algos = [[r.config["algo"] for r, _ in g] for g in groups]
    assert sorted(map(len, algos)) == [1, 1, 1, 1, 1, 1, 3, 3]  # bc (4) alone; pvp and dqn: 4 each = 3 + 1
    assert all(len(set(a)) == 1 for a in algos)
    assert driver.group_runs([(r, False) for r in runs], 1) == [[(r, False)] for r in runs]
    other = Run("x", {**runs[0].config, "steps": 999}, {})
    assert len(driver.group_runs([(runs[0], False), (other, False)], 4)) == 2  # a different schedule


def test_pvp_released_runs_are_never_grouped():
    runs = expand(_spec({"algo": ["pvp-released"], "seed": [0, 1, 2]}))
    assert [len(g) for g in driver.group_runs([(r, False) for r in runs], 3)] == [1, 1, 1]


def test_a_batched_sweep_ends_every_run_as_the_unbatched_sweep(tmp_path):
    axes = {"human.epsilon": [0.0, 0.2], "seed": [0, 1]}
    plain = driver.run(_spec(axes), tmp_path / "plain", workers=1, progress=False)
    batched = driver.run(_spec(axes, batch=4), tmp_path / "batched", workers=1, progress=False)
    assert set(plain["status"]) == set(batched["status"]) == {"done"}
    assert batched["worker"].nunique() == 1  # one group, one process
    for run_id in plain["id"]:
        _same_files(tmp_path / "plain" / "runs" / run_id, tmp_path / "batched" / "runs" / run_id)


def test_a_bad_batch_is_refused_before_any_run(tmp_path):
    with pytest.raises(SpecError, match="batch must be a positive integer"):
        driver.run(_spec({"seed": [0]}, batch=0), tmp_path / "out", progress=False)


def test_a_run_that_cannot_start_fails_alone_in_its_group(tmp_path):
    spec = _spec({"seed": [0, 1, 2]}, batch=3)
    ids = [r.id for r in expand(spec)]
    bad = tmp_path / "out" / "runs" / ids[1]
    bad.mkdir(parents=True)
    RunConfig.from_dict({**TINY, "seed": 7}).save(bad / "config.toml")  # another run's directory
    df = driver.run(spec, tmp_path / "out", progress=False).set_index("id")
    assert df.loc[ids[1], "status"] == "failed" and "another configuration" in df.loc[ids[1], "error"]
    assert df.loc[ids[0], "status"] == df.loc[ids[2], "status"] == "done"


def test_sigkill_mid_group_then_rerun_resumes_every_run_exactly(tmp_path):
    steps = 600  # a checkpoint every 100 steps; caught past step 300 (> 13 KB of steps.csv, ~40 bytes a row)
    path = tmp_path / "spec.toml"
    path.write_text(f'batch = 3\n[base]\ntask = "minigrid-empty"\nsteps = {steps}\n'
                    '[base.learner]\nbatch_size = 32\nlearning_starts = 20\ngradient_steps = 1\n'
                    '[base.eval]\nevery = 300\nepisodes = 2\n[base.run]\nprogress = false\ncheckpoint_every = 100\n'
                    '[axes]\n"human.kappa" = [0.0, 0.3]\nseed = [0, 1, 2]\n')
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "pvp_hitl.cli", "sweep", str(path), "--out", str(out), "--workers", "1",
           "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline, caught = time.time() + 200, False
    try:
        while time.time() < deadline and proc.poll() is None and not caught:
            time.sleep(0.1)
            runs = list((out / "runs").glob("*")) if (out / "runs").exists() else []
            started = [d for d in runs if (d / "checkpoint.pt").exists() and not (d / "summary.json").exists()]
            caught = len(started) >= 2 and all((d / "steps.csv").stat().st_size > 13_000 for d in started)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    assert caught, "the sweep was not caught with a group mid-way"
    subprocess.run(cmd, check=True, capture_output=True, timeout=300)
    index = index_rows(out)
    assert len(index) == 6 and all(r["status"] == "done" for r in index.values())
    for run_id, row in index.items():
        run = out / "runs" / run_id
        assert list(pd.read_csv(run / "steps.csv").step) == list(range(steps))  # each step once
        single = tmp_path / "single" / run_id
        train(RunConfig.from_dict(json.loads(row["config"])), single)
        _same_files(run, single)
