"""Sweeps end to end: grid expansion and ids, the local pool, SIGKILL + resume, failures, bad input (the report and
the backends: test_report.py, test_backends.py)."""

import json
import os
import signal
import socket
import sqlite3
import subprocess
import sys
import time

import pytest

from pvp_hitl import cli
from pvp_hitl.sweeps import driver
from pvp_hitl.sweeps import spec as sweep
from tests.pvp_hitl.sweeps.sweep_index import index_rows
from tests.pvp_hitl.sweeps.tiny import GRID, TINY, spec, steps_logged, toml_spec

# -- spec and ids ---------------------------------------------------------------------------------


def test_expand_gives_the_grid_with_readable_stable_ids_and_exclude_rules():
    runs = sweep.expand(spec(GRID, exclude=[{"algo": "dqn", "human.epsilon": 0.1}]))
    assert len(runs) == 6 and len({r.id for r in runs}) == 6
    assert not any(r.config["algo"] == "dqn" and r.config["human"]["epsilon"] == 0.1 for r in runs)
    first = runs[0]
    assert first.id.startswith("pvp-minigrid-empty-eps0-s0-") and len(first.id.rsplit("-", 1)[1]) == 8
    assert sweep.expand(spec(GRID))[0].id == first.id  # stable
    # 0 and 0.0 are the same run; any other change of the config is another id
    assert sweep.expand(spec({"human.epsilon": [0]}))[0].id == sweep.expand(spec({"human.epsilon": [0.0]}))[0].id
    assert sweep.expand(spec({"seed": [0]}, steps=151))[0].id != sweep.expand(spec({"seed": [0]}))[0].id
    # an exclude value list matches any of its elements; a whole-grid exclusion is an error
    assert len(sweep.expand(spec(GRID, exclude=[{"algo": ["dqn", "pvp"], "seed": 1}]))) == 4
    with pytest.raises(sweep.SpecError, match="no runs"):
        sweep.expand(spec({"seed": [0]}, exclude=[{"algo": "pvp"}]))


def _closed_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("bad, kwargs, match", [
    (spec({"seed": [0]}, human={"epsilom": 0.1}), {}, r"\[base\].*human\.epsilom"),
    (spec({"human.epsilom": [0.1]}), {}, r"unknown config key 'human\.epsilom'"),
    (spec({"human.epsilon": []}), {}, r"human\.epsilon is empty"),
    (spec({"steps": ["ten"]}), {}, r"steps = 'ten'.*must be int"),
    (spec({"steps": 10}), {}, r"give a list"),
    ({"base": TINY, "axis": {"seed": [0]}}, {}, r"unknown sweep spec key.*axis"),
    (spec({"seed": [0]}, exclude=[{"algoo": "dqn"}]), {}, r"\[\[exclude\]\].*algoo"),
    (spec({"seed": [0]}), {"backend": "ray", "address": f"127.0.0.1:{_closed_port()}"}, r"cannot reach the Ray"),
    (spec({"seed": [0]}), {"backend": "slurm"}, r"unknown sweep backend"),
    (spec({"seed": [0]}), {"workers": 0}, r"workers must be a positive"),
    (spec({"seed": [0]}, **{"steps.x": 1}), {}, r"config key steps.x: steps is a value \(150\), not a table"),
    (spec({"task_options.foo": [1]}), {}, r"takes no option 'foo' \(task_options.foo\)"),
    (spec({"seed": [0]}, learner={"max_grad_norm": 0.0}), {}, r"learner.max_grad_norm must be > 0"),
])
def test_bad_input_fails_before_any_run(tmp_path, bad, kwargs, match):
    start = time.time()
    with pytest.raises((ValueError, RuntimeError), match=match):
        driver.run(bad, tmp_path / "out", progress=False, **kwargs)
    assert time.time() - start < 10
    assert not (tmp_path / "out").exists()


def test_an_exclude_rule_on_a_task_option_drops_the_matching_runs(tmp_path, capsys):
    runs = sweep.expand(spec({"task_options.size": [6, 8]}, exclude=[{"task_options.size": 6}]))
    assert [r.config["task_options"] for r in runs] == [{"size": 8}]  # was KeyError: 'task_options.size'
    assert len(sweep.expand(spec({"seed": [0, 1]}, exclude=[{"task_options.size": 6}]))) == 2  # unset: no match
    path = tmp_path / "spec.toml"
    path.write_text('[base]\ntask = "minigrid-empty"\n[axes]\n"task_options.size" = [6, 8]\n[[exclude]]\n'
                    '"task_options.size" = 6\n')
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "out"), "--dry-run"]) == 0
    assert capsys.readouterr().out.count("\n") == 1


# -- local pool -----------------------------------------------------------------------------------


def test_a_2x2x2_sweep_completes_with_8_distinct_done_runs(grid):
    out, df = grid
    assert len(df) == 8 and df["id"].nunique() == 8 and set(df["status"]) == {"done"}
    index = index_rows(out)
    assert len(index) == 8 and all(r["status"] == "done" and r["attempts"] == 1 for r in index.values())
    for run_id, r in index.items():
        run_dir = out / "runs" / run_id
        assert json.loads(r["summary"]) == json.loads((run_dir / "summary.json").read_text())
        assert steps_logged(run_dir) == list(range(150))
        assert r["duration"] > 0 and r["started_at"] < r["ended_at"] and r["error"] is None
    assert {(c["algo"], c["human"]["epsilon"], c["seed"]) for c in df["config"]} == {
        (a, e, s) for a in GRID["algo"] for e in GRID["human.epsilon"] for s in GRID["seed"]}


def test_rerunning_a_finished_sweep_skips_every_run(grid):
    out, _ = grid
    mtimes = {p: p.stat().st_mtime_ns for p in (out / "runs").glob("*/summary.json")}
    df = driver.run(spec(GRID), out, workers=2, progress=False)
    assert set(df["status"]) == {"done"} and set(df["attempts"]) == {1}
    assert {p: p.stat().st_mtime_ns for p in mtimes} == mtimes


def test_a_failing_run_is_recorded_with_its_traceback_and_retried_only_when_asked(tmp_path):
    out = tmp_path / "out"
    axes = {"learner.q_value_bound": [1.0, 1e30]}  # the second one's losses overflow: NonFiniteLoss at run time
    df = driver.run(spec(axes), out, workers=2, progress=False)
    status = dict(zip(df["learner.q_value_bound"], df["status"], strict=True))
    assert status == {1.0: "done", 1e30: "failed"}
    bad = df[df["status"] == "failed"].iloc[0]
    assert "Traceback" in bad["error"] and "NaN or infinite" in bad["error"] and bad["attempts"] == 1
    df = driver.run(spec(axes), out, workers=2, progress=False)
    assert sorted(df["attempts"]) == [1, 1]  # nothing re-run
    df = driver.run(spec(axes), out, workers=2, progress=False, retry_failed=True)
    by_bound = {r["learner.q_value_bound"]: r for _, r in df.iterrows()}
    assert by_bound[1e30]["attempts"] == 2 and by_bound[1e30]["status"] == "failed"
    assert by_bound[1.0]["attempts"] == 1


def test_a_sweep_with_an_out_of_range_value_fails_before_any_run(tmp_path):
    with pytest.raises(sweep.SpecError, match=r"human.epsilon must be a probability in \[0, 1\], got 2.0"):
        driver.run(spec({"human.epsilon": [0.0, 2.0]}), tmp_path / "out", workers=2, progress=False)
    assert not (tmp_path / "out").exists()
    with pytest.raises(sweep.SpecError, match="algo 'td3' is TD3-based"):
        sweep.expand(spec({"algo": ["pvp", "td3"]}))  # the combination with the discrete task


def test_an_unrecorded_finish_is_marked_done_and_a_partial_run_is_resumed(tmp_path):
    out = tmp_path / "out"
    s = spec({"seed": [0, 1]}, steps=200)
    driver.run(s, out, workers=2, progress=False)
    (first, second), db = sorted(index_rows(out)), sqlite3.connect(out / "index.sqlite")
    # first: finished but the driver died before recording it; second: killed after a checkpoint
    db.execute("UPDATE runs SET status = 'running', summary = NULL")
    db.commit()
    db.close()
    (out / "runs" / second / "summary.json").unlink()
    assert (out / "runs" / second / "checkpoint.pt").exists()
    df = driver.run(s, out, workers=2, progress=False).set_index("id")
    assert set(df["status"]) == {"done"}
    assert df.loc[first, "attempts"] == 1 and json.loads(index_rows(out)[first]["summary"])["total_steps"] == 200
    assert df.loc[second, "attempts"] == 2 and df.loc[second, "mode"] == "resumed"
    assert steps_logged(out / "runs" / second) == list(range(200))


def test_sigkill_of_the_driver_then_rerun_completes_every_run_exactly_once(tmp_path):
    path = toml_spec(tmp_path / "spec.toml", GRID, steps=200)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "pvp_hitl.cli", "sweep", str(path), "--out", str(out), "--workers", "2",
           "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline, done_at_kill = time.time() + 150, {}
    try:
        while time.time() < deadline and proc.poll() is None:
            time.sleep(0.2)
            try:
                index = index_rows(out)
            except sqlite3.Error:
                continue
            done = {i for i, r in index.items() if r["status"] == "done"}
            running = [i for i, r in index.items() if r["status"] == "running"]
            partial = any((out / "runs" / i / "checkpoint.pt").exists() for i in running)
            if 1 <= len(done) < 8 and (partial or len(done) >= 4):
                done_at_kill = {i: (out / "runs" / i / "summary.json").stat().st_mtime_ns for i in done}
                break
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    assert done_at_kill, "the sweep was not caught mid-way (between 1 and 7 runs done)"
    assert any(r["status"] != "done" for r in index_rows(out).values())
    subprocess.run(cmd, check=True, capture_output=True, timeout=300)
    index = index_rows(out)
    assert len(index) == 8 and all(r["status"] == "done" for r in index.values())
    for run_id in index:
        assert steps_logged(out / "runs" / run_id) == list(range(200))  # each step once
    for run_id, mtime in done_at_kill.items():  # not re-run
        assert index[run_id]["attempts"] == 1
        assert (out / "runs" / run_id / "summary.json").stat().st_mtime_ns == mtime


# -- Ray ------------------------------------------------------------------------------------------


def _descendants(pid):
    """Every process below ``pid`` (from /proc: pid -> parent pid)."""
    parents = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    parents[int(entry)] = int(f.read().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
    found, frontier = set(), {pid}
    while frontier:
        frontier = {p for p, parent in parents.items() if parent in frontier} - found
        found |= frontier
    return found


def _alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"  # a zombie has ended
    except OSError:
        return False


def test_killing_the_driver_alone_leaves_no_worker_running(tmp_path):
    path = toml_spec(tmp_path / "spec.toml", {"seed": [0, 1, 2, 3]}, steps=3000)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "pvp_hitl.cli", "sweep", str(path), "--out", str(out), "--workers", "2",
           "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline, below = time.time() + 120, set()
        while time.time() < deadline and not any((out / "runs").glob("*/steps.csv")):
            time.sleep(0.2)
        below = _descendants(proc.pid)
        assert len(below) >= 3, f"the sweep did not start its fork server and workers: {below}"
        os.kill(proc.pid, signal.SIGKILL)  # the driver alone, not its process group
        proc.wait()
        deadline = time.time() + 20
        while time.time() < deadline and any(_alive(p) for p in below):
            time.sleep(0.2)
        left = sorted(p for p in below if _alive(p))
        assert left == [], f"{len(left)} of {len(below)} sweep processes outlived the driver"
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def test_task_options_reach_the_task_in_training_evaluation_and_a_sweep(tmp_path):
    from pvp_hitl.config import RunConfig
    from pvp_hitl.run.trainer import Trainer

    cfg = RunConfig.from_dict({"task": "highway", "algo": "pvp", "steps": 60, "task_options": {"destination": 300},
                               "learner": {"hidden": [16]}, "eval": {"every": 0, "episodes": 1},
                               "run": {"progress": False}})
    trainer = Trainer(cfg, tmp_path / "run")
    assert trainer.task.config["destination"] == 300 and trainer.eval_task.config["destination"] == 300
    assert "task_options" not in RunConfig().to_dict()  # unset: existing run ids and checkpoints unchanged
    runs = sweep.expand({"base": {"task": "highway", "algo": "pvp", "steps": 60},
                         "axes": {"task_options.destination": [300, 400]}, "exclude": []})
    assert sorted(r.config["task_options"]["destination"] for r in runs) == [300, 400]
    with pytest.raises(ValueError, match="config key task_options must be dict"):
        RunConfig.from_dict({"task_options": 5})


def test_the_humans_new_parameters_keep_old_ids_at_their_defaults_and_are_abbreviated_otherwise():
    old = {"base": {"task": "minigrid-empty", "steps": 300},
           "axes": {"human.epsilon": [0.1], "human.kappa": [0.2], "human.release_after": [2], "seed": [0]}}
    pinned = "pvp-minigrid-empty-eps0.1-kappa0.2-rel2-s0-99d35ba3"  # the id on c5f2a0f
    defaults = {"action_noise": "none", "action_sigma": 0, "lapse_length": 1, "no_brake": False,
                "takeover_rule": "oracle", "density_threshold": 0.05}
    explicit = {**old, "base": {**old["base"], "human": defaults}}
    assert sweep.expand(old)[0].id == sweep.expand(explicit)[0].id == pinned
    assert not set(defaults) & set(sweep.expand(explicit)[0].config["human"])
    axes = {"human.kappa": [0.2], "human.lapse_length": [5], "human.kappa_end": [0.4], "human.no_brake": [True],
            "human.action_noise": ["gaussian"], "human.action_sigma": [0.1]}
    run = sweep.expand({"base": {"task": "highway", "steps": 300}, "axes": axes})[0]
    assert run.id.startswith("pvp-highway-kappa0.2-lapse5-kapend0.4-nobraketrue-noisegaussian-sig0.1-s0-")
    assert run.config["human"]["lapse_length"] == 5.0 and run.config["human"]["no_brake"] is True


def test_monitor_bound_keeps_old_ids_when_off_and_a_run_it_stops_is_done(tmp_path):
    old = {"base": {"task": "minigrid-empty", "steps": 300},
           "axes": {"human.epsilon": [0.1], "human.kappa": [0.2], "human.release_after": [2], "seed": [0]}}
    off = {**old, "base": {**old["base"], "run": {"monitor_bound": "off"}}}
    assert sweep.expand(off)[0].id == "pvp-minigrid-empty-eps0.1-kappa0.2-rel2-s0-99d35ba3"  # the id on c5f2a0f
    axes = {"run.monitor_bound": ["stop"], "human.delay": [2]}  # kappa = epsilon = 0 with a delay: violated
    df = driver.run(spec(axes), tmp_path, workers=1, progress=False)
    (run_id,) = df["id"]
    assert "monitor_boundstop" in run_id and df["status"].iloc[0] == "done"
    summary = json.loads((tmp_path / "runs" / run_id / "summary.json").read_text())
    assert summary["stopped_by"] == "bound_monitor" and summary["total_steps"] < 150
    again = driver.run(spec(axes), tmp_path, workers=1, progress=False)  # a finding, not a run to resume
    assert set(again["status"]) == {"done"} and set(again["attempts"]) == {1}


# -- results that were edited, and files that name nothing ------------------------------------------------
def test_the_driver_does_not_adopt_an_edited_summary(tmp_path, capsys):
    out = tmp_path / "out"
    s = spec({"seed": [0, 1]}, steps=150)
    driver.run(s, out, workers=1, progress=False)
    edited = sorted((out / "runs").iterdir())[0]
    summary = json.loads((edited / "summary.json").read_text())
    (edited / "summary.json").write_text(json.dumps({**summary, "intervention_rate": 0.001}))
    for name in ("index.sqlite", "index.sqlite-wal", "index.sqlite-shm"):  # the index lost: rebuilt from summaries
        (out / name).unlink(missing_ok=True)
    df = driver.run(s, out, workers=1, progress=False).set_index("id")
    assert df.loc[edited.name, "status"] == "failed" and df.loc[edited.name, "summary"] is None
    assert "summary.json was edited" in df.loc[edited.name, "error"]
    assert int((df["status"] == "done").sum()) == 1


def test_a_spec_that_is_not_utf8_names_the_file(tmp_path, capsys):
    path = toml_spec(tmp_path / "spec.toml", {"seed": [0]})
    path.write_bytes(path.read_bytes() + b"# caf\xe9\n")
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "out"), "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"cannot read sweep spec {path}: 'utf-8' codec can't decode" in err


