"""A sweep worker's runs (pvp_hitl/sweeps/worker.py): a run directory it cannot continue is moved aside to
``runs/<id>.damaged-N``, never deleted, and the run starts afresh."""

import pandas as pd

from pvp_hitl.sweeps import driver

SPEC = {"base": {"task": "minigrid-empty", "steps": 150,
                 "learner": {"batch_size": 32, "learning_starts": 20, "gradient_steps": 1},
                 "eval": {"every": 0, "episodes": 2}, "run": {"progress": False, "checkpoint_every": 100}},
        "axes": {"seed": [0, 1, 2]}}


def _aside(run, n):
    return run.with_name(f"{run.name}.damaged-{n}")


def test_a_sweep_moves_a_damaged_run_aside_instead_of_deleting_it_and_runs_it_again(tmp_path, capsys):
    out = tmp_path / "out"
    driver.run(SPEC, out, workers=2, progress=False)
    unreadable, no_config, no_checkpoint = sorted((out / "runs").iterdir())
    (unreadable / "summary.json").write_text("{not json")
    (no_config / "config.toml").unlink()
    (no_config / "summary.json").unlink()
    for name in ("checkpoint.pt", "checkpoint.prev.pt", "summary.json"):  # killed before its first checkpoint
        (no_checkpoint / name).unlink()
    for run in (unreadable, no_config, no_checkpoint):
        (run / "notes.txt").write_text("a person's notes")
    capsys.readouterr()
    df = driver.run(SPEC, out, workers=2, progress=False)
    err = capsys.readouterr().err
    assert set(df["status"]) == {"done"}
    for run, why in ((unreadable, "summary.json cannot be read"), (no_config, "no config.toml"),
                     (no_checkpoint, "no checkpoint")):
        assert (_aside(run, 1) / "notes.txt").read_text() == "a person's notes"
        assert len(pd.read_csv(_aside(run, 1) / "steps.csv")) == 150
        assert f"moved {run} aside to {_aside(run, 1).name} (" in err and why in err
        assert list(pd.read_csv(run / "steps.csv").step) == list(range(150)) and not (run / "notes.txt").exists()
    (unreadable / "summary.json").write_text("")  # damaged again: the next number
    driver.run(SPEC, out, workers=2, progress=False)
    assert _aside(unreadable, 2).is_dir() and _aside(unreadable, 1).is_dir()


def test_a_worker_takes_the_drivers_project_variables_and_drops_the_ones_the_driver_has_not(monkeypatch):
    import os

    from pvp_hitl.sweeps.worker import adopt_env, project_env

    monkeypatch.setenv("PVP_HITL_STALE", "from the fork server's start")
    monkeypatch.setenv("OTHER_VARIABLE", "kept")
    monkeypatch.delenv("PVP_HITL_METADRIVE_OFFLINE", raising=False)
    adopt_env({"PVP_HITL_METADRIVE_OFFLINE": "1"})  # set by the driver after the fork server started
    assert os.environ["PVP_HITL_METADRIVE_OFFLINE"] == "1" and "PVP_HITL_STALE" not in os.environ
    assert os.environ["OTHER_VARIABLE"] == "kept" and project_env() == {"PVP_HITL_METADRIVE_OFFLINE": "1"}
    adopt_env(None)  # a task from an older driver: nothing changes
    assert project_env() == {"PVP_HITL_METADRIVE_OFFLINE": "1"}
