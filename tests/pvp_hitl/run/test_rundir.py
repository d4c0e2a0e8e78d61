"""Run directories (pvp_hitl/run/rundir.py): what counts as empty, and what the next writer cleans up."""

import os
import subprocess
import sys

import pytest

from pvp_hitl.config import RunConfig
from pvp_hitl.run.rundir import RunDirError, RunLock
from pvp_hitl.run.trainer import resume, train


def small(steps) -> RunConfig:
    return RunConfig.from_dict({
        "task": "minigrid-empty", "algo": "pvp", "steps": steps, "seed": 0,
        "learner": {"batch_size": 32, "learning_starts": 20, "gradient_steps": 1, "buffer_size": 5000},
        "eval": {"every": 0, "episodes": 2}, "run": {"checkpoint_every": 100, "progress": False}})


def test_a_directory_holding_only_temporary_files_of_killed_writes_counts_as_empty_for_a_new_run(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / ".config.toml.a1b2c3d4.tmp").write_text("killed at the first rename")
    train(small(100), run)
    assert (run / "summary.json").exists() and not list(run.glob("*.tmp"))


def test_resume_removes_the_temporary_files_of_killed_writes_and_nothing_else(tmp_path):
    run = tmp_path / "run"
    train(small(150), run)
    (run / "summary.json").unlink()
    leftovers = [".summary.json.k3j4h5g6.tmp", ".weights.pt.abcd_123.tmp", "..checkpoint.pt.new.zz9yx8w7.tmp",
                 ".steps.csv.q1w2e3r4.tmp"]
    kept = ["notes.txt", ".notes.tmp", "draft.tmp"]  # a person's files
    for name in leftovers + kept:
        (run / name).write_text("x")
    resume(run)
    assert (run / "summary.json").exists()
    assert sorted(p.name for p in run.iterdir() if p.name in leftovers + kept) == sorted(kept)


def test_a_run_locked_by_another_process_is_refused_naming_its_pid_and_free_once_it_exits(tmp_path):
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys; from pathlib import Path; from pvp_hitl.run.rundir import RunLock; "
         f"lock = RunLock(Path({str(tmp_path)!r})); lock.acquire(); print('held', flush=True); sys.stdin.read()"],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline() == "held\n"
        with pytest.raises(RunDirError, match=rf"another process \(pid {holder.pid}\) is writing the run in "):
            RunLock(tmp_path).acquire()
    finally:
        holder.communicate("")  # its stdin closed: it exits, and the kernel drops its lock
    with RunLock(tmp_path) as lock:
        assert (tmp_path / ".lock").read_text() == str(os.getpid()) and lock is not None
