"""SB3 baseline runs are SB3 files too (issue 34, point 2): model.zip that PPO.load, load_policy and eval read."""

import json

import numpy as np
import pytest
from stable_baselines3 import PPO

from pvp_hitl.cli import main as cli
from pvp_hitl.config import RunConfig
from pvp_hitl.run.policy import load_policy
from pvp_hitl.run.trainer import train


@pytest.fixture(scope="module")
def ppo_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("sb3") / "run"
    train(RunConfig.from_dict({"task": "minigrid-empty", "algo": "ppo", "steps": 64, "seed": 0,
                               "eval": {"every": 32, "episodes": 2}, "run": {"progress": False}}), out)
    return out


def test_ppo_load_reads_the_run_and_acts_as_load_policy_does(ppo_run):
    model = PPO.load(ppo_run / "model.zip", device="cpu")
    policy = load_policy(ppo_run)
    batch = np.stack([policy.task.observation_space.sample() for _ in range(5)])
    actions, state = policy.predict(batch, deterministic=True)
    assert state is None and actions.shape == (5,)
    np.testing.assert_array_equal(actions, model.predict(batch, deterministic=True)[0])
    assert load_policy(ppo_run, "best").predict(batch[0])[0].shape == ()


def test_pvp_hitl_eval_evaluates_an_sb3_run(ppo_run, capsys):
    assert cli(["eval", str(ppo_run), "--episodes", "2"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["episodes"] == 2 and result["takeover_rate"] == 0.0


def test_a_run_without_its_model_zip_says_so(ppo_run, tmp_path):
    import shutil

    run = tmp_path / "run"
    shutil.copytree(ppo_run, run)
    (run / "model.zip").unlink()
    with pytest.raises(ValueError, match="has no model.zip"):
        load_policy(run)
