"""Export of a run to Minari (pvp_hitl.run.export): a dataset whose episodes are the run's steps and observations,
whose environment a fresh interpreter recovers."""

import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

import pvp_hitl
from pvp_hitl import cli
from pvp_hitl.run.trainer import resume, train
from tests.pvp_hitl.fakes import small


def test_a_run_exports_to_minari_and_loads_back(tmp_path, capsys):
    import minari

    out = tmp_path / "run"
    train(small(steps=130, run={"log_observations": True, "progress": False, "checkpoint_every": 50}), out)
    resume(out, steps=170)  # an extension after a cut episode keeps the observation log aligned
    assert cli.main(["export", str(out), "--out", str(tmp_path / "datasets")]) == 0
    assert "episodes" in capsys.readouterr().out
    import os

    os.environ["MINARI_DATASETS_PATH"] = str(tmp_path / "datasets")
    try:
        dataset = minari.load_dataset("pvp_hitl/minigrid-empty/run-v0")
    finally:
        os.environ.pop("MINARI_DATASETS_PATH")
    steps = pd.read_csv(out / "steps.csv")
    assert dataset.total_steps == len(steps) == 170 and dataset.total_episodes == steps.episode.nunique()
    episodes = list(dataset.iterate_episodes())
    first = steps[steps.episode == 0]
    assert list(episodes[0].actions) == list(first.action_behavior)
    assert list(episodes[0].infos["action_novice"]) == list(first.action_novice)
    assert list(episodes[0].infos["intervene"]) == list(first.intervene)
    obs, _ = pvp_hitl.make_novice_env("minigrid-empty", "none").reset(seed=0)  # the run's first layout
    assert np.array_equal(episodes[0].observations[0], obs) and len(episodes[0].observations) == len(first) + 1
    with pytest.raises(SystemExit):
        cli.main(["export", str(out)])  # --out is required
    code = ("import os, minari; os.environ['MINARI_DATASETS_PATH'] = os.sys.argv[1]; "
            "env = minari.load_dataset('pvp_hitl/minigrid-empty/run-v0').recover_environment(); "
            "obs, _ = env.reset(seed=0); print(env.spec.id, env.spec.kwargs['task'], obs.shape)")
    fresh = subprocess.run([sys.executable, "-c", code, str(tmp_path / "datasets")], capture_output=True, text=True,
                           timeout=300)  # a fresh interpreter: pvp_hitl is imported by the spec's entry point
    assert fresh.returncode == 0, fresh.stderr
    assert fresh.stdout.split() == ["pvp_hitl/MiniGrid-Empty-v0", "minigrid-empty", "(7,", "7,", "3)"]
