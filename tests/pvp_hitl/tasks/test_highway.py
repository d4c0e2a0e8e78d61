"""The highway-easy task (the first highway task): spaces, info, expert, violation oracle, determinism, validation."""

from __future__ import annotations

import functools
import math

import gymnasium as gym
import numpy as np
import pytest
from highway_env.envs.common.observation import KinematicObservation
from hypothesis import given, settings
from hypothesis import strategies as st

from pvp_hitl.tasks import EpisodeOver, make_task
from pvp_hitl.tasks.highway.easy import HighwayEasy as Highway
from pvp_hitl.tasks.highway.expert import (
    ACCEL,
    ACCEL_TOL,
    STEER,
    STEER_TOL,
    HighwayExpert,
    HighwayOracle,
    HighwayState,
)

SEED = Highway.test_seeds[0]


@pytest.fixture
def task():
    t = make_task("highway-easy")
    yield t
    t.close()


def drive(task: Highway, steps: int) -> HighwayState:
    """Let the expert drive ``steps`` steps and return the state reached."""
    for _ in range(steps):
        task.step(task.expert(task.state()))
    return task.state()


@functools.cache
def _free_state() -> HighwayState:
    t = make_task("highway-easy")
    t.reset(seed=SEED)
    return drive(t, 20)


def nearest_edge_sign(state: HighwayState) -> float:
    """+1 if the nearer road edge is at larger y (positive steering turns towards larger y)."""
    y_min, y_max = state.road_limits
    return 1.0 if y_max - state.ego_pos[1] < state.ego_pos[1] - y_min else -1.0


# -- the task's declaration ---------------------------------------------------------------------------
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


def test_numpy_observation_equals_highway_env_kinematics(task):
    task.reset(seed=SEED + 1)
    rng = np.random.default_rng(0)
    for _ in range(40):
        noisy = np.clip(task.expert(task.state()) + rng.normal(0.0, 0.02, 2), -1.0, 1.0)
        obs, *_ = task.step(noisy.astype(np.float32))
        reference = KinematicObservation(task.env, **task.config["observation"]).observe()
        np.testing.assert_array_equal(obs, reference.reshape(-1))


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


def test_render(task):
    task.reset(seed=SEED)
    assert task.render() is None
    rendering = Highway(render_mode="rgb_array")
    rendering.reset(seed=SEED)
    frame = rendering.render()
    assert isinstance(frame, np.ndarray) and frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    rendering.close()
    with pytest.raises(ValueError, match="render_mode"):
        Highway(render_mode="human")


# -- expert ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", list(Highway.test_seeds[1:6]))
def test_expert_completes_test_episodes(task, seed):
    task.reset(seed=seed)
    steps = flagged = 0
    done, info = False, {}
    while not done:
        state = task.state()
        action = task.expert(state)
        assert action.shape == (2,) and action.dtype == np.float32 and task.action_space.contains(action)
        flagged += task.oracle(state, action)
        _, _, terminated, truncated, info = task.step(action)
        assert info["cost"] == 0.0
        steps += 1
        done = terminated or truncated
    assert truncated and info["success"] and not info["crashed"] and info["route_completion"] == 1.0
    assert steps == task.max_episode_steps
    assert flagged <= 0.02 * steps


def test_expert_is_stateless_and_recovers_lane(task):
    task.reset(seed=SEED)
    state = drive(task, 5)
    before = state.others_pos.copy()
    np.testing.assert_array_equal(task.expert(state), task.expert(state))
    np.testing.assert_array_equal(state.others_pos, before)
    # knock the car sideways with a steering pulse; the expert brings it back to a lane centre
    task.step(np.array([0.3 * -nearest_edge_sign(state), 0.0], dtype=np.float32))
    state = drive(task, 80)
    assert abs(state.ego_pos[1] - state.lane_center) < 0.2 and abs(state.ego_heading) < 0.02


# -- oracle ---------------------------------------------------------------------------------------------
def test_oracle_flags_hard_steering_off_the_road(task):
    task.reset(seed=SEED)
    state = drive(task, 10)
    expert = task.expert(state)
    towards_edge = nearest_edge_sign(state)
    for steer in (1.0, -1.0, 0.5 * towards_edge):
        action = expert.copy()
        action[STEER] = steer
        assert task.oracle.unsafe(state, action) and task.oracle(state, action)
    assert not task.oracle(state, expert)
    # the prediction comes true: holding full lock towards the edge leaves the road within 1 s
    action = expert.copy()
    action[STEER] = towards_edge
    for _ in range(10):
        _, _, terminated, _, info = task.step(action)
        if terminated:
            break
    assert terminated and info["offroad"] and info["cost"] == 1.0 and not info["success"]


def _place_lead(task: Highway, ahead: float, slower: float) -> None:
    """Move one other vehicle ``ahead`` m in front of the ego, in its lane, ``slower`` m/s slower."""
    env = task.env
    ego = env.vehicle
    lead = next(v for v in env.road.vehicles if v is not ego)
    lead.position = np.array([ego.position[0] + ahead, ego.position[1]])
    lead.heading, lead.speed = 0.0, ego.speed - slower
    lead.target_speed, lead.enable_lane_change = lead.speed, False
    lead.on_state_update()
    lead.target_lane_index = lead.lane_index


def test_oracle_flags_accelerating_into_a_close_lead(task):
    task.reset(seed=SEED)
    _place_lead(task, ahead=12.0, slower=6.0)
    state = task.state()
    expert = task.expert(state)
    assert expert[ACCEL] < -0.5  # the expert brakes hard
    full_throttle = np.array([expert[STEER], 1.0], dtype=np.float32)
    assert task.oracle.unsafe(state, full_throttle) and task.oracle(state, full_throttle)
    assert not task.oracle.unsafe(state, np.array([expert[STEER], -1.0]))
    # the prediction comes true: full throttle rear-ends the lead
    for _ in range(20):
        _, _, terminated, _, info = task.step(full_throttle)
        if terminated:
            break
    assert terminated and info["crashed"] and info["cost"] == 1.0 and not info["success"]


def test_oracle_flags_throttle_while_following(task):
    """Run the expert until it follows a lead vehicle; flooring it there strays from the expert."""
    task.reset(seed=SEED)
    for _ in range(task.max_episode_steps - 1):
        state = task.state()
        dx = state.others_pos[:, 0] - state.ego_pos[0]
        same_lane = np.abs(state.others_pos[:, 1] - state.ego_pos[1]) < 1.0
        if np.any(same_lane & (dx > 0) & (dx < 60.0)) and state.ego_speed > 15.0:
            break
        task.step(task.expert(state))
    else:
        pytest.fail("the expert never came close to a lead vehicle")
    expert = task.expert(state)
    assert not task.oracle(state, expert)
    assert task.oracle(state, np.array([expert[STEER], 1.0], dtype=np.float32))


def test_violating_actions_are_flagged(task):
    task.reset(seed=SEED)
    rng = np.random.default_rng(1)
    wide = HighwayOracle(task.expert, error_span=math.inf)
    for _ in range(40):
        state = task.state()
        for oracle in (task.oracle, wide):
            for _ in range(5):
                action = oracle.violating_action(state, rng)
                assert action is not None and task.action_space.contains(action)
                assert task.oracle(state, action) and oracle(state, action)
        task.step(task.expert(state))
    with pytest.raises(ValueError, match="error_span"):
        HighwayOracle(task.expert, error_span=1.0)


@settings(max_examples=200, deadline=None)
@given(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0))
def test_oracle_is_the_union_of_its_two_criteria(steer, accel):
    state = _free_state()
    oracle = HighwayOracle(HighwayExpert())
    action = np.zeros(2, dtype=np.float32)
    action[STEER], action[ACCEL] = steer, accel
    expert = oracle.expert(state).astype(np.float64)
    delta = np.abs(action.astype(np.float64) - expert)
    outside = delta[STEER] > STEER_TOL or delta[ACCEL] > ACCEL_TOL
    assert oracle.deviates(state, action) == outside
    assert oracle(state, action) == (outside or oracle.unsafe(state, action))


# -- determinism and input validation ------------------------------------------------------------------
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


def test_state_snapshot_reads_the_simulator_exactly(task):
    task.reset(seed=SEED + 1)
    for _ in range(15):
        state = task.state()
        others = [v for v in task.env.road.vehicles if v is not task.env.vehicle]
        raw = np.array([(*v.position, v.speed, v.heading, v.LENGTH, v.WIDTH) for v in others]).reshape(-1, 6)
        np.testing.assert_array_equal(state.others_pos, raw[:, :2])
        np.testing.assert_array_equal(state.others_heading, raw[:, 3])
        np.testing.assert_array_equal(state.others_size, raw[:, 4:6])
        heading = np.stack([np.cos(raw[:, 3]), np.sin(raw[:, 3])], axis=1)
        np.testing.assert_array_equal(state.others_vel, raw[:, 2:3] * heading)
        task.step(task.expert(state))
