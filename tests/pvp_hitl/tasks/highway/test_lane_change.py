"""``highway``'s lane-changing expert and intent-following oracle (pvp_hitl/tasks/highway/lane_change.py): it
leaves a slow lane, the oracle insists or accepts, its tolerance is an angle, its violating actions; and the
one-pass plan equals its first implementation, kept here as a frozen reference."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pvp_hitl.tasks import make_task
from pvp_hitl.tasks.highway import Highway
from pvp_hitl.tasks.highway.expert import ACCEL, STEER, HighwayState
from pvp_hitl.tasks.highway.lane_change import (
    _IN_LANE,
    B_SAFE,
    GAIN_MIN,
    GAIN_SLACK,
    GAP_CLOSING,
    GAP_HEADWAY,
    GAP_MIN,
    LanePlan,
    _idm,
    steer_to,
)

SEED = Highway.test_seeds[0]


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


def test_violating_actions_are_flagged():
    task = Highway()
    rng = np.random.default_rng(3)
    for state in (_behind_slow_car(task), task.state()):
        for _ in range(20):
            a = task.oracle.violating_action(state, rng)
            assert a is not None and task.action_space.contains(a) and task.oracle(state, a)

# -- the one-pass plan against the first implementation ----------------------------------------------------


# Frozen copy of the lane-changing expert's plan as first written (pvp_hitl/tasks/highway_lanes.py at c5436fc, numpy
# per lane; it was the helper module tests/pvp_hitl/tasks/highway_lanes_reference.py): the reference the one-pass
# version must reproduce exactly.
def reference_plan(s: HighwayState) -> LanePlan:
    """The expert's plan as first written (numpy per lane), commit c5436fc."""
    cur = s.lane_index
    n_lanes = len(s.lane_centers)
    lanes = tuple(k for k in (cur, cur - 1, cur + 1) if 0 <= k < n_lanes)
    ex, ey, v = float(s.ego_pos[0]), float(s.ego_pos[1]), s.ego_speed
    dx = s.others_pos[:, 0] - ex
    gaps = np.abs(dx) - 0.5 * (s.ego_size[0] + s.others_size[:, 0])  # bumper to bumper [m]
    vx = s.others_vel[:, 0]
    ahead, behind = dx > 0.0, dx <= 0.0
    path = np.abs(s.others_pos[:, 1] - ey) < 0.5 * (s.ego_size[1] + s.others_size[:, 1]) + 0.5
    v0, am = s.speed_limit, s.accel_max
    steer, accel, gain = [], [], []
    a_cur = 0.0
    for k, lane in enumerate(lanes):
        in_lane = np.abs(s.others_pos[:, 1] - s.lane_centers[lane]) < _IN_LANE
        lead = np.flatnonzero(ahead & in_lane)
        i = lead[np.argmin(dx[lead])] if len(lead) else -1
        a_lane = _idm(v, v0, float(gaps[i]), v - float(vx[i]), am) if i >= 0 else _idm(v, v0, math.inf, 0.0, am)
        # the command: the nearest leader in the lane or in the ego's path (both matter while changing)
        cand = np.flatnonzero(ahead & (in_lane | path))
        j = cand[np.argmin(dx[cand])] if len(cand) else -1
        a_cmd = _idm(v, v0, float(gaps[j]), v - float(vx[j]), am) if j >= 0 else _idm(v, v0, math.inf, 0.0, am)
        if k == 0:
            a_cur = a_lane
            g = 0.0
        else:
            g = a_lane - a_cur
            if i >= 0 and (gaps[i] < GAP_MIN + GAP_HEADWAY * v + GAP_CLOSING * max(v - vx[i], 0.0)
                           or a_lane < -B_SAFE):
                g = -math.inf
            back = np.flatnonzero(behind & in_lane)
            if len(back):
                f = back[np.argmax(dx[back])]
                if gaps[f] < GAP_MIN + GAP_HEADWAY * vx[f] + GAP_CLOSING * max(vx[f] - v, 0.0):
                    g = -math.inf
        steer.append(steer_to(s, float(s.lane_centers[lane])))
        accel.append(min(max(a_cmd / s.accel_max, -1.0), 1.0))
        gain.append(g)
    best = max(range(len(lanes)), key=lambda k: (gain[k], -k))  # ties: the current lane, then the left
    choice = best if gain[best] >= GAIN_MIN else 0
    target = gain[choice]
    accepted = tuple(k for k in range(len(lanes)) if gain[k] > -math.inf and gain[k] >= target - GAIN_SLACK)
    return LanePlan(lanes, tuple(steer), tuple(accel), tuple(gain), choice, accepted)


def test_one_pass_plan_equals_the_first_implementation():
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
