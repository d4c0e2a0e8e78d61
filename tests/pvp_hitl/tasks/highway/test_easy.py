"""The first highway task, ``highway-easy`` (pvp_hitl/tasks/highway/easy.py): its declaration, success rule and
time limit, determinism, input validation, and that its scene is highway-env's own."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from highway_env.envs.highway_env import HighwayEnvFast

from pvp_hitl.tasks import EpisodeOver, make_task
from pvp_hitl.tasks.highway.easy import DEFAULT_CONFIG as EASY_CONFIG
from pvp_hitl.tasks.highway.easy import HighwayEasy as Highway

SEED = Highway.test_seeds[0]


@pytest.fixture
def task():
    t = make_task("highway-easy")
    yield t
    t.close()


def test_registry_spaces_and_seeds(task):
    assert isinstance(task, Highway) and task.id == "highway-easy" and task.discrete is False
    assert task.action_space is task.action_space
    assert task.action_space == gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
    assert task.observation_space.shape == (35,) and task.observation_space.dtype == np.float32
    assert not set(task.train_seeds) & set(task.test_seeds) and len(task.test_seeds) >= 50
    assert task.max_episode_steps == 300
    obs, info = task.reset(seed=SEED)
    assert obs.dtype == np.float32 and task.observation_space.contains(obs)
    assert info["cost"] == 0.0 and info["success"] is False and info["route_completion"] == 0.0
    obs, reward, terminated, truncated, info = task.step(task.expert(task.state()))
    assert task.observation_space.contains(obs) and isinstance(reward, float)
    assert {"cost", "success", "route_completion", "crashed"} <= info.keys()
    assert info["cost"] == 0.0 and info["success"] is False and 0.0 < info["route_completion"] < 1.0


def test_config_overrides_and_time_limit():
    task = Highway(duration=2, vehicles_count=5, observation={"vehicles_count": 3})
    assert task.max_episode_steps == 20 and task.observation_space.shape == (21,)
    task.reset(seed=SEED)
    for k in range(20):
        _, _, terminated, truncated, info = task.step(task.expert(task.state()))
        assert not terminated and truncated == (k == 19) and info["success"] == (k == 19)
    assert info["route_completion"] == 1.0
    with pytest.raises(ValueError, match="ContinuousAction"):
        Highway(action={"type": "DiscreteMetaAction"})
    with pytest.raises(ValueError, match="simulation_frequency"):
        Highway(simulation_frequency=15)
    with pytest.raises(ValueError, match="lanes_cuont"):
        Highway(lanes_cuont=4)


def test_same_seed_same_observations():
    runs = []
    for _ in range(2):
        t = Highway()
        obs, _ = t.reset(seed=SEED + 7)
        trace = [obs]
        for _ in range(40):
            obs, *_ = t.step(t.expert(t.state()))
            trace.append(obs)
        runs.append(np.stack(trace))
        t.close()
    np.testing.assert_array_equal(runs[0], runs[1])
    t = Highway()
    first, _ = t.reset(seed=SEED + 7)
    t.reset(seed=SEED + 8)
    again, _ = t.reset(seed=SEED + 7)
    np.testing.assert_array_equal(first, again)
    np.testing.assert_array_equal(first, runs[0][0])
    other, _ = t.reset(seed=SEED + 8)
    assert not np.array_equal(first, other)


def test_bad_actions_and_stepping_after_the_end(task):
    with pytest.raises(EpisodeOver):
        task.step(np.zeros(2, dtype=np.float32))
    task.reset(seed=SEED)
    with pytest.raises(ValueError, match="shape"):
        task.step(np.zeros(3, dtype=np.float32))
    with pytest.raises(ValueError, match="outside"):
        task.step(np.array([1.5, 0.0], dtype=np.float32))
    with pytest.raises(ValueError, match="not finite"):
        task.step(np.array([np.nan, 0.0], dtype=np.float32))
    terminated = truncated = False
    for _ in range(task.max_episode_steps):
        _, _, terminated, truncated, _ = task.step(np.array([1.0, 0.0], dtype=np.float32))
        if terminated or truncated:
            break
    assert terminated
    with pytest.raises(EpisodeOver):
        task.step(np.zeros(2, dtype=np.float32))
    task.reset(seed=SEED)
    task.step(np.zeros(2, dtype=np.float32))


def test_highway_easy_is_highway_envs_scene():
    task = make_task("highway-easy")
    task.reset(seed=SEED)
    ref = HighwayEnvFast(config=EASY_CONFIG)
    ref.reset(seed=SEED)
    ours = np.array([(*v.position, v.speed) for v in task.env.road.vehicles])
    theirs = np.array([(*v.position, v.speed) for v in ref.road.vehicles])
    np.testing.assert_array_equal(ours, theirs)
