"""Frozen copy of the lane-changing expert's plan as first written (pvp_hitl/tasks/highway/lane_change.py at
c5436fc, numpy per lane): the reference the one-pass version must reproduce exactly."""

from __future__ import annotations

import math

import numpy as np

from pvp_hitl.tasks.highway.expert import HighwayState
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
