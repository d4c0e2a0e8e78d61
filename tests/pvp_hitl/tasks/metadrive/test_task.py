"""The MetaDrive task (pvp_hitl/tasks/metadrive/task.py), in the offline mode: the missing extra, spaces, seeds
and info, the observation without the previous action, an evaluation, shared control, a short training run.

Needs the ``[metadrive]`` extra (skipped without it), except the tests of the library without it.
"""

from __future__ import annotations

import math
import pickle
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

from pvp_hitl.tasks import make_task, task_class

# -- the extra ---------------------------------------------------------------------------------------------


def test_without_the_extra_the_task_names_it(monkeypatch):
    import pvp_hitl.tasks

    monkeypatch.setitem(sys.modules, "metadrive", None)  # import metadrive raises ImportError
    for name in [m for m in sys.modules if m.startswith("pvp_hitl.tasks.metadrive")]:  # as if never imported
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.delattr(pvp_hitl.tasks, "metadrive", raising=False)
    message = r"task 'metadrive' needs the metadrive extra: pip install 'pvp-hitl\[metadrive\]'"
    with pytest.raises(ValueError, match=message):  # task_class's error, naming the extra
        task_class("metadrive")


def test_the_simulator_free_modules_import_without_the_extra(monkeypatch):
    """The snapshot, the PPO expert's loader, the oracle and the planner read no simulator (they also run on a
    snapshot from a child process): importing them needs no metadrive."""
    import importlib

    import pvp_hitl.tasks

    monkeypatch.setitem(sys.modules, "metadrive", None)
    for name in [m for m in sys.modules if m.startswith("pvp_hitl.tasks.metadrive")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.delattr(pvp_hitl.tasks, "metadrive", raising=False)
    planner = importlib.import_module("pvp_hitl.tasks.metadrive.planner")
    expert = importlib.import_module("pvp_hitl.tasks.metadrive.expert")
    assert expert.MetaDriveOracle(planner.GuardedTeacher()).radius > 0
    with pytest.raises(ImportError, match=r"needs the metadrive extra"):
        from pvp_hitl.tasks.metadrive import MetaDrive  # noqa: F401


def test_importing_the_library_does_not_import_metadrive():
    code = "import sys, pvp_hitl, pvp_hitl.tasks, human_models, analysis; assert 'metadrive' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)

# -- declaration -------------------------------------------------------------------------------------------


def test_spaces_seeds_and_info(task):
    assert task.id == "metadrive" and task.discrete is False and task.max_episode_steps == 1500
    assert task.action_space is task.action_space and task.observation_space is task.observation_space
    assert task.action_space == gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
    assert task.observation_space.shape == (257,) and task.observation_space.dtype == np.float32
    assert len(task.train_seeds) == len(task.test_seeds) == 50 and task.train_seeds[0] == 100
    assert not set(task.train_seeds) & set(task.test_seeds)
    obs, info = task.reset(seed=task.test_seeds[1])
    assert obs.dtype == np.float32 and task.observation_space.contains(obs)
    assert info["cost"] == 0.0 and info["success"] is False
    state = task.state()
    np.testing.assert_array_equal(state.obs, obs)
    assert state.expert_obs.shape == (275,) and pickle.loads(pickle.dumps(state)).speed == state.speed
    obs, reward, terminated, truncated, info = task.step(task.expert(state))
    assert task.observation_space.contains(obs) and isinstance(reward, float) and not (terminated or truncated)
    assert {"cost", "success", "route_completion", "crash", "out_of_road"} <= info.keys()

    from pvp_hitl.tasks.metadrive import MetaDrive, assets_present

    if not assets_present():
        with pytest.raises(ValueError, match="assets"):
            MetaDrive(render_mode="rgb_array")


def test_the_novice_does_not_see_its_previous_action_unless_asked(task):
    from pvp_hitl.tasks.metadrive import LAST_ACTION

    full = make_task("metadrive", last_action=True)  # a second simulator: runs in a child process
    try:
        assert full.observation_space.shape == (259,)
        action = np.array([0.3, 0.7], dtype=np.float32)
        for t in (task, full):
            t.reset(seed=task.test_seeds[0])
        obs, full_obs = task.step(action)[0], full.step(action)[0]
        np.testing.assert_allclose(full_obs[list(LAST_ACTION)], (action + 1) / 2, atol=1e-6)  # what is left out
        np.testing.assert_array_equal(obs, np.delete(full_obs, LAST_ACTION))
        np.testing.assert_array_equal(task.state().obs, obs)
    finally:
        full.close()
    with pytest.raises(ValueError, match="last_action must be True or False, got 'yes'"):
        make_task("metadrive", last_action="yes")

# -- evaluation, shared control, training ------------------------------------------------------------------


def test_an_evaluation_builds_no_state_and_plays_the_episodes_of_shared_control_without_a_human(md):
    from human_models import NoHuman
    from pvp_hitl.envs.novice_env import NoviceEnv
    from pvp_hitl.run.evaluation import evaluate

    def policy(obs):  # steer towards the side with more room, from the observation
        return np.array([np.clip(4.0 * (obs[0] - obs[1]), -1.0, 1.0), 0.6], dtype=np.float32)

    def forbidden():
        raise AssertionError("an evaluation step asked for a state snapshot (IDM, road, others)")

    # two fresh simulators: Bullet replays a scene bit-identically only with the same history
    task, shared = make_task("metadrive", horizon=60), make_task("metadrive", horizon=60, process="subprocess")
    try:
        task.state = forbidden
        scores = evaluate(task, policy, 2, "val")
        env = NoviceEnv(shared, NoHuman(), seeds="val")  # shared control builds a state on every step
        returns, costs, completions = [], [], []
        for seed in shared.val_seeds[:2]:
            obs, _ = env.reset(options={"task_seed": seed})
            ret = cost = 0.0
            done = False
            while not done:
                obs, _, terminated, truncated, info = env.step(policy(obs))
                ret, cost, done = ret + info["reward"], cost + info["cost"], terminated or truncated
            returns.append(ret)
            costs.append(cost)
            completions.append(info["route_completion"])
        assert scores["episodic_return"] == np.mean(returns) and scores["episodic_cost"] == np.mean(costs)
        assert scores["route_completion"] == np.mean(completions) and 0.0 < scores["route_completion"]
    finally:
        task.close()
        shared.close()


def test_passes_the_pettingzoo_api_test(md):
    from pettingzoo.test import api_test

    from pvp_hitl import make_shared_env

    env = make_shared_env("metadrive")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            api_test(env, num_cycles=40, verbose_progress=False)
    finally:
        env.close()


def test_a_short_pvp_run_writes_its_summary(md, tmp_path):
    from analysis.bound import check
    from pvp_hitl.config import RunConfig
    from pvp_hitl.run.trainer import train
    from pvp_hitl.tasks.metadrive import MetaDrive

    class ShortMetaDrive(MetaDrive):  # the trainer makes its evaluation task as type(task)()
        def __init__(self, **kwargs):
            super().__init__(horizon=200, **kwargs)

    cfg = RunConfig.from_dict({"task": "metadrive", "algo": "pvp", "steps": 100, "seed": 0,
                               "eval": {"every": 0, "episodes": 1}, "run": {"progress": False}})
    summary = train(cfg, tmp_path, task=ShortMetaDrive())
    assert (tmp_path / "summary.json").exists() and summary["total_steps"] == 100
    assert summary["human_steps"] > 0 and summary["final_eval"] is not None
    import pandas as pd

    steps = pd.read_csv(tmp_path / "steps.csv", usecols=["episode", "cost"])
    hit = steps["cost"] > 0
    onsets = hit & ~(hit.shift(1, fill_value=False) & (steps["episode"] == steps["episode"].shift(1)))
    assert summary["crash_events"] == int(onsets.sum()) and summary["total_safety_cost"] == float(steps["cost"].sum())
    report = check(tmp_path, incomplete="keep")
    assert report.verdict in ("holds", "violated", "inconclusive")
    errors = [e for per_weighting in report.identities.values() if isinstance(per_weighting, dict)
              for e in per_weighting.values() if isinstance(e, float)]
    assert errors and all(not abs(e) > 1e-9 for e in errors)  # the estimator identities hold (NaN: undefined)


def test_the_authors_simulated_human_on_the_ppo_teacher_takes_over_by_density_and_samples_the_teacher(md):
    """takeover_rule density + action_noise teacher (pvp4real's FakeHumanEnv) with the shipped PPO expert: each
    step's takeover is the expert's Gaussian density at a_n, unclipped mean and raw std, below 0.05; a_h is a draw
    of that Gaussian."""
    from human_models.actions import log_density
    from pvp_hitl.envs.novice_env import make_novice_env

    env = make_novice_env("metadrive", {"takeover_rule": "density", "action_noise": "teacher"}, seed=0,
                          teacher="ppo")
    env.reset(seed=0)
    rng, z, took = np.random.default_rng(0), [], 0
    for _ in range(40):
        mean, std = env.task.expert.distribution(env.state)
        a_n = np.clip(mean + rng.normal(0, 1, 2) * np.array([0.03, 0.5]), -1, 1).astype(np.float32)
        expected = log_density(a_n, np.asarray(mean, float), np.asarray(std, float)) < math.log(0.05)
        _, _, terminated, truncated, rec = env.step(a_n)
        assert rec["intervene"] == expected
        took += expected
        inside = np.abs(rec["action_human"]) < 1
        z += list(((rec["action_human"] - mean) / std)[inside])
        if terminated or truncated:
            env.reset()
    env.close()
    assert 0 < took < 40 and abs(np.mean(z)) < 0.6 and 0.6 < np.std(z) < 1.5
