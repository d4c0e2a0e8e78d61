"""The simulator shared by the highway tasks (pvp_hitl/tasks/highway/sim.py): the numpy Kinematics array, rendering,
the state snapshot, the traffic options."""

from __future__ import annotations

import numpy as np
import pytest
from highway_env.envs.common.observation import KinematicObservation

from pvp_hitl.tasks import make_task
from pvp_hitl.tasks.highway.easy import HighwayEasy as Highway
from pvp_hitl.tasks.highway.task import Highway as DestinationHighway

SEED = Highway.test_seeds[0]


@pytest.fixture
def task():
    t = make_task("highway-easy")
    yield t
    t.close()


def test_numpy_observation_equals_highway_env_kinematics(task):
    task.reset(seed=SEED + 1)
    rng = np.random.default_rng(0)
    for _ in range(40):
        noisy = np.clip(task.expert(task.state()) + rng.normal(0.0, 0.02, 2), -1.0, 1.0)
        obs, *_ = task.step(noisy.astype(np.float32))
        reference = KinematicObservation(task.env, **task.config["observation"]).observe()
        np.testing.assert_array_equal(obs, reference.reshape(-1))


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


def test_traffic_knobs_reach_the_simulator():
    task = DestinationHighway(traffic_speed=[11.0, 13.0], vehicles_count=12, lanes_count=4, traffic_headstart=60.0)
    task.reset(seed=SEED)
    ego = task.env.vehicle
    others = [v for v in task.env.road.vehicles if v is not ego]
    assert len(others) == 12 and len(task.state().lane_centers) == 4
    assert all(11.0 <= v.speed <= 13.0 and v.target_speed == v.speed for v in others)
    assert all(not v.enable_lane_change for v in others)
    assert min(v.position[0] for v in others) - ego.position[0] > 60.0
