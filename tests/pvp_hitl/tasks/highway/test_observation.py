"""The highway task's lane-structured observation: what each feature reads, the blocked lane, and the task's
choice of observation."""

from __future__ import annotations

import numpy as np
import pytest

from pvp_hitl.tasks.highway.expert import HighwayState
from pvp_hitl.tasks.highway.observation import LANE_OBS_SIZE, lane_observation

EGO, LEFT, CURRENT, RIGHT = slice(0, 4), slice(4, 10), slice(10, 16), slice(16, 22)


def state(lane: int = 1, y_offset: float = 0.0, heading: float = 0.0, speed: float = 25.0,
          others: tuple[tuple[float, float, float], ...] = ()) -> HighwayState:
    """Three 4-m lanes at y = 0, 4, 8; the ego at x = 0 in ``lane``; others as (x, y, speed), 5 x 2 m."""
    centers = np.array([0.0, 4.0, 8.0])
    pos = np.array([[x, y] for x, y, _ in others]).reshape(-1, 2)
    vel = np.array([[v, 0.0] for *_, v in others]).reshape(-1, 2)
    return HighwayState(
        ego_pos=np.array([0.0, centers[lane] + y_offset]), ego_heading=heading, ego_speed=speed,
        ego_size=(5.0, 2.0), lane_index=lane, lane_centers=centers, road_limits=(-2.0, 10.0), speed_limit=30.0,
        others_pos=pos, others_vel=vel, others_heading=np.zeros(len(others)), others_size=np.tile([5.0, 2.0],
                                                                                                  (len(others), 1)),
        steer_max=0.15, accel_max=5.0, max_speed=40.0, crashed=False,
    )


def test_lane_features_read_leader_follower_gaps_speeds_and_time_to_collision():
    s = state(others=((25.0, 4.5, 15.0), (-30.0, 3.8, 30.0), (10.0, 7.0, 25.0), (60.0, 4.2, 20.0)))
    obs = lane_observation(s)
    assert obs.shape == (LANE_OBS_SIZE,) and obs.dtype == np.float32
    # current lane: the nearest leader (gap 25 - 5 = 20 m, 10 m/s slower: inverse TTC 0.5/s), not the one at 60 m
    np.testing.assert_allclose(obs[CURRENT], [1.0, 20 / 50 - 1, -10 / 15, 0.5 - 1, 25 / 50 - 1, 5 / 15], atol=1e-6)
    np.testing.assert_allclose(obs[LEFT], [1.0, 1.0, 0.0, -1.0, 1.0, 0.0])  # a free lane
    np.testing.assert_allclose(obs[RIGHT][:4], [1.0, 5 / 50 - 1, 0.0, -1.0], atol=1e-6)  # same speed: no closing


def test_a_lane_beyond_the_road_reads_blocked():
    obs = lane_observation(state(lane=0))
    np.testing.assert_array_equal(obs[LEFT], [-1.0, -1.0, 0.0, 1.0, -1.0, 0.0])
    assert obs[CURRENT][0] == 1.0 and obs[RIGHT][0] == 1.0
    assert lane_observation(state(lane=2))[RIGHT][0] == -1.0


def test_ego_features_are_offset_heading_speed_and_road_position():
    obs = lane_observation(state(y_offset=1.0, heading=0.1, speed=30.0))
    np.testing.assert_allclose(obs[EGO], [0.5, 0.5, 0.5, 2 * (5.0 + 2.0) / 12 - 1], atol=1e-6)
    close = lane_observation(state(others=((6.0, 4.0, 5.0),)))  # closing at 20 m/s on a 1 m gap: capped
    assert close[CURRENT][3] == 1.0 and close[CURRENT][1] == pytest.approx(1 / 50 - 1)
    overlap = lane_observation(state(others=((3.0, 4.0, 5.0),)))  # bumpers overlap: the gap clips at -1
    assert overlap[CURRENT][1] == -1.0 and np.all(np.abs(overlap) <= 1.0)
