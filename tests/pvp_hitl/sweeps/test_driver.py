"""The sweep driver under SIGINT and SIGTERM (pvp_hitl/sweeps/driver.py, docs/design.md "Stopping a run"):
one line, exit 130/143, the running runs checkpointed, and the next invocation resumes them."""

import json
import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from tests.pvp_hitl.sweeps.sweep_index import index_rows

STEPS = 400
SPEC = f"""[base]
task = "minigrid-empty"
steps = {STEPS}
[base.learner]
batch_size = 32
learning_starts = 20
gradient_steps = 1
[base.eval]
every = 0
episodes = 2
[axes]
seed = [0, 1]
"""


def _default_sigint():
    signal.signal(signal.SIGINT, signal.SIG_DFL)  # as in a terminal, even where this process ignores it


def _rows(run):
    path = run / "steps.csv"
    return sum(1 for _ in open(path, "rb")) - 1 if path.exists() else 0


@pytest.mark.parametrize(("sig", "to_group"), [(signal.SIGINT, True), (signal.SIGTERM, False)])
def test_a_stop_signal_checkpoints_the_running_runs_and_the_next_invocation_resumes_them(tmp_path, sig, to_group):
    """SIGINT to the process group (Ctrl-C in a terminal), SIGTERM to the driver alone (``kill PID``)."""
    (tmp_path / "spec.toml").write_text(SPEC)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "pvp_hitl.cli", "sweep", str(tmp_path / "spec.toml"), "--out", str(out),
           "--workers", "2", "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=_default_sigint)
    try:
        deadline = time.time() + 150
        while time.time() < deadline and proc.poll() is None:
            runs = list((out / "runs").glob("*")) if (out / "runs").exists() else []
            if len(runs) == 2 and all(_rows(r) > 100 for r in runs):
                break
            time.sleep(0.1)
        assert proc.poll() is None, "the sweep ended before it could be stopped"
        os.killpg(proc.pid, sig) if to_group else proc.send_signal(sig)
        _, err = proc.communicate(timeout=120)
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    assert proc.returncode == 128 + sig.value
    assert err.count("\n") == 1 and f"stopped by {sig.name}" in err and "resume with: pvp-hitl sweep" in err, err
    index = index_rows(out)
    assert {r["status"] for r in index.values()} == {"pending"}
    for run_id in index:
        run = out / "runs" / run_id
        summary = json.loads((run / "summary.json").read_text())
        assert summary["stopped_by"] == sig.name and (run / "checkpoint.pt").exists()
        assert 100 < summary["total_steps"] == _rows(run) < STEPS
    subprocess.run(cmd, check=True, capture_output=True, timeout=300)
    index = index_rows(out)
    assert {(r["status"], r["mode"]) for r in index.values()} == {("done", "resumed")}
    for run_id in index:
        assert list(pd.read_csv(out / "runs" / run_id / "steps.csv").step) == list(range(STEPS))  # each step once


def test_a_second_driver_on_the_same_sweep_directory_is_refused_and_runs_nothing(tmp_path):
    import tomllib

    from pvp_hitl.sweeps import driver

    (tmp_path / "runs").mkdir()
    first = driver._lock(tmp_path)
    try:
        with pytest.raises(RuntimeError, match=f"another sweep driver is running on {tmp_path}"):
            driver.run(tomllib.loads(SPEC), tmp_path, workers=1, progress=False)
    finally:
        first.release()
    assert not list((tmp_path / "runs").iterdir())
