"""The default highway task (issue 16): destination success, reward, traffic knobs, lane-changing expert,
the intent-following oracle, the API checkers; and that highway-easy is highway-env's scene unchanged."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from highway_env.envs.highway_env import HighwayEnvFast
from pettingzoo.test import api_test

from pvp_hitl import make_novice_env, make_shared_env
from pvp_hitl.tasks import make_task
from pvp_hitl.tasks.highway import Highway
from pvp_hitl.tasks.highway.easy import DEFAULT_CONFIG as EASY_CONFIG
from pvp_hitl.tasks.highway.expert import ACCEL, STEER
from pvp_hitl.tasks.highway.lane_change import steer_to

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


def test_traffic_knobs_reach_the_simulator():
    task = Highway(traffic_speed=[11.0, 13.0], vehicles_count=12, lanes_count=4, traffic_headstart=60.0)
    task.reset(seed=SEED)
    ego = task.env.vehicle
    others = [v for v in task.env.road.vehicles if v is not ego]
    assert len(others) == 12 and len(task.state().lane_centers) == 4
    assert all(11.0 <= v.speed <= 13.0 and v.target_speed == v.speed for v in others)
    assert all(not v.enable_lane_change for v in others)
    assert min(v.position[0] for v in others) - ego.position[0] > 60.0


def test_the_inlined_neighbour_search_changes_nothing():
    traces = []
    for fast in (False, True):
        task = Highway(fast_road=fast, prune_behind=None, vehicles_count=15)
        task.reset(seed=SEED + 3)
        rows = []
        for _ in range(60):
            task.step(task.expert(task.state()))
            rows.append(np.array([v.position for v in task.env.road.vehicles]).ravel())
        traces.append(np.concatenate(rows))
    np.testing.assert_array_equal(traces[0], traces[1])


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


def test_highway_easy_is_highway_envs_scene():
    task = make_task("highway-easy")
    task.reset(seed=SEED)
    ref = HighwayEnvFast(config=EASY_CONFIG)
    ref.reset(seed=SEED)
    ours = np.array([(*v.position, v.speed) for v in task.env.road.vehicles])
    theirs = np.array([(*v.position, v.speed) for v in ref.road.vehicles])
    np.testing.assert_array_equal(ours, theirs)


# -- expert and oracle ---------------------------------------------------------------------------------
def _behind_slow_car(task: Highway):
    """The ego in the middle lane 25 m behind a car 10 m/s slower, the other lanes free nearby."""
    task.reset(seed=SEED)
    env = task.env
    ego = env.vehicle
    others = [v for v in env.road.vehicles if v is not ego]
    centers = task.state().lane_centers
    ego.position = np.array([ego.position[0], centers[1]])
    ego.heading, ego.speed = 0.0, 25.0
    ego.lane_index = env.road.network.get_closest_lane_index(ego.position, ego.heading)
    ego.lane = env.road.network.get_lane(ego.lane_index)
    lead = others[0]
    lead.position = np.array([ego.position[0] + 25.0, centers[1]])
    lead.heading, lead.speed = 0.0, 15.0
    for v in others[1:]:
        v.position = np.array([ego.position[0] + 400.0 + 30.0 * others.index(v), v.position[1]])
    return task.state()


def test_expert_leaves_a_slow_lane_and_the_oracle_insists():
    task = Highway()
    state = _behind_slow_car(task)
    plan = task.expert.plan(state)
    assert plan.lanes[plan.choice] != state.lane_index and plan.insists
    expert = task.expert(state)
    assert not task.oracle(state, expert)
    keep = np.array([steer_to(state, state.lane_center), expert[ACCEL]], dtype=np.float32)
    # inside highway-easy's steering box (0.15 of pi/4 rad) ...
    assert abs(keep[STEER] - expert[STEER]) * state.steer_max < 0.15 * math.pi / 4
    assert task.oracle.deviates(state, keep)  # ... yet staying behind the slow car deviates


def test_oracle_accepts_a_lane_change_on_a_free_road():
    task = Highway()
    state = _behind_slow_car(task)
    task.env.road.vehicles = [task.env.vehicle]  # a free road: every lane is as good
    state = task.state()
    plan = task.expert.plan(state)
    assert plan.choice == 0 and len(plan.accepted) == len(plan.lanes) == 3 and not plan.insists
    expert = task.expert(state)
    for lane in plan.lanes:
        change = np.array([steer_to(state, float(state.lane_centers[lane])), expert[ACCEL]], dtype=np.float32)
        assert not task.oracle(state, change)
    assert task.oracle(state, np.array([expert[STEER], 1.0], dtype=np.float32)) == (expert[ACCEL] < 0.5)
    assert task.oracle(state, np.array([-0.6, expert[ACCEL]], dtype=np.float32))


@pytest.mark.parametrize("steering_range", [0.15, math.pi / 4])
def test_oracle_steering_tolerance_is_an_angle_whatever_the_steering_range(steering_range):
    task = Highway(action={"steering_range": [-steering_range, steering_range]})
    state = _behind_slow_car(task)
    task.env.road.vehicles = [task.env.vehicle]  # a free road: lane keeping is the one plan within reach
    state = task.state()
    assert state.steer_max == steering_range
    expert, plan = task.expert(state), task.expert.plan(state)
    lowest, highest = min(plan.steer), max(plan.steer)  # every lane is accepted on a free road
    for steer, flagged in [(expert[STEER] + 0.04 / state.steer_max, False),
                           (highest + 0.06 / state.steer_max, True), (lowest - 0.06 / state.steer_max, True)]:
        a = np.array([steer, expert[ACCEL]], dtype=np.float32)
        assert task.oracle.deviates(state, a) == flagged, steer


def test_highway_steers_within_a_range_fit_for_highway_speed():
    assert list(make_task("highway").env.action_type.steering_range) == [-0.15, 0.15]
    assert list(make_task("highway-easy").env.action_type.steering_range) == [-math.pi / 4, math.pi / 4]


def test_violating_actions_are_flagged():
    task = Highway()
    rng = np.random.default_rng(3)
    for state in (_behind_slow_car(task), task.state()):
        for _ in range(20):
            a = task.oracle.violating_action(state, rng)
            assert a is not None and task.action_space.contains(a) and task.oracle(state, a)


def test_expert_drives_test_episodes_without_cost():
    task = make_task("highway")
    for seed in task.test_seeds[:2]:
        _, _, info, _ = run(task, task.expert, seed)
        assert info["cost"] == 0.0 and info["route_completion"] > 0.9


# -- the API checkers on the new task -------------------------------------------------------------------
def test_passes_gymnasium_check_env():
    check_env(make_novice_env("highway", {"epsilon": 0.1, "kappa": 0.1}, seed=0), skip_render_check=True)


def test_passes_pettingzoo_api_test():
    env = make_shared_env("highway")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        api_test(env, num_cycles=100, verbose_progress=False)


def test_one_pass_plan_equals_the_first_implementation():
    from highway_lanes_reference import reference_plan  # same folder

    task = make_task("highway")
    rng = np.random.default_rng(0)
    compared = 0
    for seed, sigma in ((SEED, 0.0), (SEED + 1, 0.1), (7, 0.3)):
        task.reset(seed=seed)
        for _ in range(60):
            s = task.state()
            assert task.expert.plan(s) == reference_plan(s)
            compared += 1
            a = np.clip(task.expert(s) + rng.normal(0.0, sigma, 2), -1.0, 1.0).astype(np.float32)
            _, _, terminated, truncated, _ = task.step(a)
            if terminated or truncated:
                break
    assert compared >= 100
