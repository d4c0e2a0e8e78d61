"""The ego's path is recovered from the logged observations (lane observations and Kinematics rows)."""

import numpy as np

from paper_figures.trajectories import ego_path, stage_picks


def test_ego_path_denormalises_lateral_position_and_integrates_speed():
    obs = np.zeros((3, 35), dtype=np.float32)
    obs[:, 2] = [0.0, 1 / 3, 2 / 3]  # y normalised by ±4 m per lane, 3 lanes: 0, 4, 8 m
    obs[:, 3] = 0.25  # vx normalised by ±80 m/s: 20 m/s
    x, y = ego_path(obs, lanes=3)
    np.testing.assert_allclose(y, [0.0, 4.0, 8.0], atol=1e-5)
    np.testing.assert_allclose(x, [0.0, 2.0, 4.0], atol=1e-5)  # 20 m/s x 0.1 s per step


def test_ego_path_reads_the_lane_observation_road_position_and_speed():
    obs = np.zeros((3, 22), dtype=np.float32)
    obs[:, 3] = [-2 / 3, 0.0, 2 / 3]  # across a 12 m road from y = -2 m: lane centres 0, 4, 8 m
    obs[:, 2] = 0.0  # speed / 20 - 1: 20 m/s
    x, y = ego_path(obs, lanes=3)
    np.testing.assert_allclose(y, [0.0, 4.0, 8.0], atol=1e-5)
    np.testing.assert_allclose(x, [0.0, 2.0, 4.0], atol=1e-5)


def test_early_middle_and_late_are_distinct_episodes_whatever_the_run_length():
    """Issue 34, point 6: never one episode drawn as two stages."""
    assert stage_picks([0, 1, 2, 3, 4], [0, 1, 2, 3, 4, 5]) == {"early": 0, "middle": 2, "late": 4}
    assert stage_picks([0], [0, 1, 2]) == {"early": 0, "middle": 1, "late": 2}  # unfinished ones fill in
    assert stage_picks([0], [0, 1]) == {"early": 0, "late": 1}
    assert stage_picks([], [7]) == {"early": 7}
