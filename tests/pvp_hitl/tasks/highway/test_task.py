"""The default highway task, ``highway`` (pvp_hitl/tasks/highway/task.py; issue 16): destination success, reward,
config validation, determinism, the observation it picks, the steering range, the API checkers."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import api_test

from pvp_hitl import make_novice_env, make_shared_env
from pvp_hitl.tasks import make_task
from pvp_hitl.tasks.highway import Highway
from pvp_hitl.tasks.highway.observation import LANE_OBS_SIZE, lane_observation

SEED = Highway.test_seeds[0]


SMALL = {"vehicles_count": 6, "duration": 4}  # short, light episodes for the rule tests


def run(task, policy, seed=SEED):
    """One episode of ``policy(state)``; returns (steps, summed reward, last info, terminated)."""
    task.reset(seed=seed)
    total, k = 0.0, 0
    while True:
        _, r, terminated, truncated, info = task.step(policy(task.state()))
        total += r
        k += 1
        if terminated or truncated:
            return k, total, info, terminated


def test_registry_spaces_and_defaults():
    task = make_task("highway")
    assert isinstance(task, Highway) and task.id == "highway" and task.max_episode_steps == 300
    assert task.observation_space.shape == (22,) and task.action_space.shape == (2,)
    assert task.config["destination"] > 0 and task.config["vehicles_count"] == 30
    assert make_task("highway-easy").id == "highway-easy"
    obs, info = task.reset(seed=SEED)
    assert task.observation_space.contains(obs) and info["route_completion"] == 0.0


def test_arriving_is_success_and_ends_the_episode():
    task = Highway(destination=40.0, **SMALL)
    steps, total, info, terminated = run(task, task.expert)
    assert terminated and info["success"] and info["route_completion"] == 1.0 and info["cost"] == 0.0
    assert steps < task.max_episode_steps
    covered = task._x - task._x0  # slightly past the destination on the arrival step
    cfg = task.config
    assert total == pytest.approx(cfg["progress_reward"] * covered / 40.0 + cfg["arrival_reward"])


def test_a_braking_car_fails_at_the_time_limit():
    task = Highway(**SMALL)
    brake = np.array([0.0, -1.0], dtype=np.float32)
    steps, total, info, terminated = run(task, lambda s: brake)
    assert not terminated and steps == task.max_episode_steps and not info["success"]
    assert 0.0 < info["route_completion"] < 0.2 and total == pytest.approx(
        task.config["progress_reward"] * info["route_completion"])


def test_a_crash_is_penalised_and_not_a_success():
    task = Highway(**SMALL)
    full_lock = np.array([1.0, 0.0], dtype=np.float32)
    _, total, info, terminated = run(task, lambda s: full_lock)
    assert terminated and info["cost"] == 1.0 and not info["success"]
    assert total < -task.config["crash_penalty"] + task.config["progress_reward"] * info["route_completion"] + 1e-6


def test_same_seed_same_run():
    runs = []
    for _ in range(2):
        task = Highway()
        task.reset(seed=SEED + 5)
        runs.append(np.stack([task.step(task.expert(task.state()))[0] for _ in range(40)]))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_bad_config_values_are_named():
    for kwargs, match in [({"destination": -5}, "destination"), ({"traffic_speed": [20, 10]}, "traffic_speed"),
                          ({"traffic_speed": 3}, "traffic_speed"), ({"vehicles_count": -1}, "vehicles_count"),
                          ({"lanes_count": 0}, "lanes_count"), ({"vehicles_density": 0}, "vehicles_density"),
                          ({"crash_penalty": float("nan")}, "crash_penalty"), ({"destnation": 3}, "destnation")]:
        with pytest.raises(ValueError, match=match):
            Highway(**kwargs)
    with pytest.raises(ValueError, match="destination"):
        make_task("highway-easy", destination=100.0)  # a task key of highway only


def test_highway_observes_lanes_by_default_and_kinematics_on_request():
    task = make_task("highway")
    assert task.observation_space.shape == (LANE_OBS_SIZE,) and task.observation_space is task.observation_space
    obs, _ = task.reset(seed=Highway.test_seeds[0])
    for _ in range(30):
        assert task.observation_space.contains(obs)
        np.testing.assert_array_equal(obs, lane_observation(task.state()))
        obs, *_ = task.step(task.expert(task.state()))
    kin = make_task("highway", observation_kind="kinematics")
    assert kin.observation_space.shape == (35,) and kin.reset(seed=0)[0].shape == (35,)
    with pytest.raises(ValueError, match="observation_kind.*'pixels'"):
        make_task("highway", observation_kind="pixels")


def test_highway_steers_within_a_range_fit_for_highway_speed():
    assert list(make_task("highway").env.action_type.steering_range) == [-0.15, 0.15]
    assert list(make_task("highway-easy").env.action_type.steering_range) == [-math.pi / 4, math.pi / 4]


def test_expert_drives_test_episodes_without_cost():
    task = make_task("highway")
    for seed in task.test_seeds[:2]:
        _, _, info, _ = run(task, task.expert, seed)
        assert info["cost"] == 0.0 and info["route_completion"] > 0.9

# -- the API checkers ---------------------------------------------------------------------------------


def test_passes_gymnasium_check_env():
    check_env(make_novice_env("highway", {"epsilon": 0.1, "kappa": 0.1}, seed=0), skip_render_check=True)


def test_passes_pettingzoo_api_test():
    env = make_shared_env("highway")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        api_test(env, num_cycles=100, verbose_progress=False)
