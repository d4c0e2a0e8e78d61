"""The lane-changing expert and its oracle for the ``highway`` task (rules in :mod:`pvp_hitl.tasks.highway`).

:class:`LaneChangeExpert` is IDM (Treiber et al. 2000) car following plus MOBIL-style lane selection
(Kesting, Treiber & Helbing 2007): for the ego's lane and each adjacent lane it computes the IDM
acceleration behind that lane's leader; an adjacent lane is *safe* when the gaps to its leader and to
its follower exceed a speed-dependent minimum (a headway plus the closing speed times a reaction
time) and the ego would not have to brake harder than ``B_SAFE``; its *gain* is its acceleration minus
the current lane's. The expert heads for the safe lane of largest gain above ``GAIN_MIN`` (else it
keeps its lane), steering with the lane-keeping cascade of :mod:`pvp_hitl.tasks.highway.expert`
towards that lane's centre, and accelerates with the IDM of the nearest leader in its path.

:class:`LaneChangeOracle` reuses the look-ahead of :class:`~pvp_hitl.tasks.highway.expert.HighwayOracle`
and replaces its deviation rule by one that follows the expert's intent: the *accepted* lanes are the
safe lanes whose gain is within ``GAIN_SLACK`` of the expert's choice (the choice itself, and the
current lane when changing gains little). An action deviates iff it lies outside every accepted
lane's tolerance box; when the current lane is *not* accepted (the expert insists on leaving it), a
box's steering side towards staying is ``INTENT_TOL_RAD`` instead of ``STEER_TOL_RAD``, because at
highway speed the first steering of a lane change (~0.04-0.06 rad) is within ``STEER_TOL_RAD`` of lane
keeping. Both steering tolerances are angles, divided by the state's ``steer_max`` (the task's steering
range) to give the box in normalised units; the acceleration tolerance is highway-easy's ``ACCEL_TOL``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from pvp_hitl.tasks.highway.expert import (
    ACCEL,
    ACCEL_TOL,
    ERROR_SPAN,
    HEAD_TAU,
    IDM_ACC,
    IDM_BRAKE,
    IDM_DELTA,
    IDM_GAP,
    IDM_HEADWAY,
    LAT_TAU,
    MAX_YAW_RATE,
    STEER,
    HighwayOracle,
    HighwayState,
)

GAIN_MIN = 0.3  # [m/s^2] MOBIL threshold: change lanes only for at least this much acceleration gain
GAIN_SLACK = 0.5  # [m/s^2] a safe lane within this of the expert's choice is accepted by the oracle
# The oracle's steering tolerances are physical (rad of steering angle), so that they mean the same whatever
# the task's steering range; the box in normalised units is tolerance / steer_max.
STEER_TOL_RAD = 0.05  # |steering - expert's| above this (2.9 deg) is a deviation
INTENT_TOL_RAD = 0.0236  # the tolerance on the side of staying when the current lane is not accepted (1.35 deg)
B_SAFE = 3.0  # [m/s^2] the hardest braking a lane change may need of the ego
GAP_MIN, GAP_HEADWAY, GAP_CLOSING = 4.0, 0.4, 1.5  # [m], [s], [s]: the minimum gap to a lane's leader/follower
CHANGE_LAT_SPEED = 2.5  # [m/s] lateral speed cap of the cascade (the lane-keeping expert's is 2.0)
_IN_LANE = 3.0  # [m] others closer than this to a lane's centre are in that lane (a lane is 4 m wide)


@dataclass(frozen=True, slots=True)
class LanePlan:
    """The expert's view of one state: per candidate lane its centre, steering, acceleration, gain."""

    lanes: tuple[int, ...]  # candidate lane indices (current first)
    steer: tuple[float, ...]
    accel: tuple[float, ...]
    gain: tuple[float, ...]  # [m/s^2], 0 for the current lane; -inf for an unsafe lane
    choice: int  # position in ``lanes`` of the expert's lane
    accepted: tuple[int, ...]  # positions in ``lanes`` the oracle accepts

    @property
    def insists(self) -> bool:
        """True iff the current lane is not accepted (the expert wants out of it)."""
        return 0 not in self.accepted


def _idm(v: float, v0: float, gap: float, dv: float, a_max: float) -> float:
    """IDM acceleration [m/s^2] at speed ``v`` towards ``v0`` with a leader ``gap`` m ahead closing at
    ``dv``, clipped to the car's [-a_max, a_max]."""
    free = 1.0 - (max(v, 0.0) / v0) ** IDM_DELTA
    if gap == math.inf:
        return IDM_ACC * free
    wanted = IDM_GAP + max(v * IDM_HEADWAY + v * dv / (2.0 * math.sqrt(IDM_ACC * IDM_BRAKE)), 0.0)
    return max(IDM_ACC * (free - (wanted / max(gap, 0.1)) ** 2), -a_max)


def steer_to(s: HighwayState, y_target: float, max_lat_speed: float = CHANGE_LAT_SPEED) -> float:
    """Normalised steering of the lateral-position -> heading cascade towards ``y = y_target``."""
    v = max(s.ego_speed, 5.0)
    error = float(s.ego_pos[1]) - y_target
    lat_speed = min(max(-error / LAT_TAU, -max_lat_speed), max_lat_speed)
    course = math.asin(min(max(lat_speed / v, -1.0), 1.0))
    yaw_rate = min(max((course - s.ego_heading) / HEAD_TAU, -MAX_YAW_RATE), MAX_YAW_RATE)
    beta = math.asin(min(max(yaw_rate * s.ego_size[0] / (2.0 * v), -0.9), 0.9))
    return min(max(math.atan(2.0 * math.tan(beta)) / s.steer_max, -1.0), 1.0)


class LaneChangeExpert:
    """IDM + MOBIL-style lane changes on a :class:`HighwayState` (module doc). A pure function of the
    state; the plan of the last state seen is kept (keyed by identity) for the oracle's calls."""

    def __init__(self) -> None:
        self._last: tuple[HighwayState, LanePlan, np.ndarray] | None = None

    def __call__(self, state: HighwayState) -> np.ndarray:
        return self._cached(state)[2].copy()

    def plan(self, state: HighwayState) -> LanePlan:
        """The candidate lanes, their actions and gains, the choice and the accepted lanes."""
        return self._cached(state)[1]

    def _cached(self, state: HighwayState) -> tuple[HighwayState, LanePlan, np.ndarray]:
        last = self._last
        if last is None or last[0] is not state:
            plan = self._plan(state)
            action = np.array([plan.steer[plan.choice], plan.accel[plan.choice]], dtype=np.float32)
            last = self._last = (state, plan, action)
        return last

    @staticmethod
    def _plan(s: HighwayState) -> LanePlan:
        cur = s.lane_index
        n_lanes = len(s.lane_centers)
        lanes = tuple(k for k in (cur, cur - 1, cur + 1) if 0 <= k < n_lanes)
        centers = [float(s.lane_centers[lane]) for lane in lanes]
        ex, ey, v = float(s.ego_pos[0]), float(s.ego_pos[1]), s.ego_speed
        e_len, e_wid = s.ego_size
        n = len(lanes)
        lead, cand, back = [-1] * n, [-1] * n, [-1] * n  # per lane: leader, nearest in lane or path, follower
        lead_dx, cand_dx, back_dx = [math.inf] * n, [math.inf] * n, [-math.inf] * n
        xs, ys = s.others_pos[:, 0].tolist(), s.others_pos[:, 1].tolist()
        lens, wids = s.others_size[:, 0].tolist(), s.others_size[:, 1].tolist()
        vx = s.others_vel[:, 0].tolist()
        gaps = []
        for i, (x, y, ln, w) in enumerate(zip(xs, ys, lens, wids, strict=True)):
            dx = x - ex
            gaps.append(abs(dx) - 0.5 * (e_len + ln))  # bumper to bumper [m]
            in_path = abs(y - ey) < 0.5 * (e_wid + w) + 0.5
            for k, c in enumerate(centers):  # one pass; strict comparisons keep the first of equals
                in_lane = abs(y - c) < _IN_LANE
                if dx > 0.0:
                    if in_lane and dx < lead_dx[k]:
                        lead[k], lead_dx[k] = i, dx
                    if (in_lane or in_path) and dx < cand_dx[k]:
                        cand[k], cand_dx[k] = i, dx
                elif in_lane and dx > back_dx[k]:
                    back[k], back_dx[k] = i, dx
        v0, am = s.speed_limit, s.accel_max
        steer, accel, gain = [], [], []
        a_cur = 0.0
        for k in range(n):
            i, j = lead[k], cand[k]
            a_lane = _idm(v, v0, gaps[i], v - vx[i], am) if i >= 0 else _idm(v, v0, math.inf, 0.0, am)
            # the command: the nearest leader in the lane or in the ego's path (both matter while changing)
            a_cmd = _idm(v, v0, gaps[j], v - vx[j], am) if j >= 0 else _idm(v, v0, math.inf, 0.0, am)
            if k == 0:
                a_cur = a_lane
                g = 0.0
            else:
                g = a_lane - a_cur
                if i >= 0 and (gaps[i] < GAP_MIN + GAP_HEADWAY * v + GAP_CLOSING * max(v - vx[i], 0.0)
                               or a_lane < -B_SAFE):
                    g = -math.inf
                f = back[k]
                if f >= 0 and gaps[f] < GAP_MIN + GAP_HEADWAY * vx[f] + GAP_CLOSING * max(vx[f] - v, 0.0):
                    g = -math.inf
            steer.append(steer_to(s, centers[k]))
            accel.append(min(max(a_cmd / s.accel_max, -1.0), 1.0))
            gain.append(g)
        best = max(range(len(lanes)), key=lambda k: (gain[k], -k))  # ties: the current lane, then the left
        choice = best if gain[best] >= GAIN_MIN else 0
        target = gain[choice]
        accepted = tuple(k for k in range(len(lanes)) if gain[k] > -math.inf and gain[k] >= target - GAIN_SLACK)
        return LanePlan(lanes, tuple(steer), tuple(accel), tuple(gain), choice, accepted)


class LaneChangeOracle(HighwayOracle):
    """``C(s, a) = 1`` iff the look-ahead predicts a collision or leaving the road, or ``a`` lies outside
    the tolerance box of every accepted lane (module doc)."""

    def __init__(self, expert: LaneChangeExpert, error_span: float = ERROR_SPAN) -> None:
        super().__init__(expert, error_span)  # type: ignore[arg-type]  # only __call__ is used there
        self.lane_expert = expert

    def tolerance(self, state: HighwayState) -> np.ndarray:
        """The box's half widths in normalised units: :data:`STEER_TOL_RAD` / steer_max and ``ACCEL_TOL``."""
        return np.array([STEER_TOL_RAD / state.steer_max, ACCEL_TOL])

    def deviates(self, state: HighwayState, action: Any) -> bool:
        """True iff ``action`` is outside the tolerance box of every lane the oracle accepts."""
        plan = self.lane_expert.plan(state)
        a_st, a_acc = float(action[STEER]), float(action[ACCEL])
        steer_tol, intent_tol = STEER_TOL_RAD / state.steer_max, INTENT_TOL_RAD / state.steer_max
        for k in plan.accepted:
            if abs(a_acc - plan.accel[k]) > ACCEL_TOL:
                continue
            d = a_st - plan.steer[k]
            if k == 0 or not plan.insists:
                if abs(d) <= steer_tol:
                    return False
                continue
            towards = 1.0 if state.lane_centers[plan.lanes[k]] > state.ego_pos[1] else -1.0
            if -intent_tol <= d * towards <= steer_tol:
                return False
        return True

    def violating_action(self, state: HighwayState, rng: np.random.Generator) -> np.ndarray | None:
        """An action with ``C = 1`` from the ring around the expert's action of
        :meth:`HighwayOracle.violating_action`, redrawn while an accepted lane's box holds it."""
        for _ in range(64):
            a = super().violating_action(state, rng)
            if a is None or self(state, a):
                return a
        return None
