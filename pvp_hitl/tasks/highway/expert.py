"""The highway task's state snapshot, its expert and its violation oracle (see :mod:`pvp_hitl.tasks.highway`).

Nothing here steps the simulator: the expert and the oracle read a :class:`HighwayState` only (the
rules are described in the task's module doc). Both cache their per-state work keyed by the state
object, so one environment step computes the expert's action once, and C(s, a_n) and C(s, a_h)
share the state's part of the look-ahead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

STEER, ACCEL = 0, 1
STEER_TOL = 0.15  # |a_steer - expert_steer| above this is a violation (normalised units)
ACCEL_TOL = 0.5  # |a_accel - expert_accel| above this is a violation (normalised units)
ERROR_SPAN = 2.0  # violating_action draws from the ring between the tolerance box and ERROR_SPAN x it
LOOKAHEAD_S = 1.0  # look-ahead horizon of the oracle [s]
LOOKAHEAD_DT = 0.1  # its integration step [s]
_TOL = np.array([STEER_TOL, ACCEL_TOL])  # indexed by STEER, ACCEL
_REAR_LATERAL = 2.5  # others behind the ego and laterally closer than this [m] are ignored
_RELEVANT_RANGE = 70.0  # others farther than this [m] cannot be reached within the horizon
_STEPS = round(LOOKAHEAD_S / LOOKAHEAD_DT)  # look-ahead steps
_T = (LOOKAHEAD_DT * np.arange(1, _STEPS + 1))[:, None, None]  # the look-ahead instants, (K, 1, 1) [s]
_BOX_SLACK = 1e-3  # [m] added to the bounding boxes of the collision pre-test, >> rounding errors

# Expert gains: IDM (Treiber et al.) for speed, a cascade lateral-position -> heading controller.
IDM_ACC, IDM_BRAKE, IDM_GAP, IDM_HEADWAY, IDM_DELTA = 3.0, 4.0, 5.0, 1.5, 4.0
LAT_TAU, HEAD_TAU, MAX_LAT_SPEED, MAX_YAW_RATE = 1.5, 0.4, 2.0, 1.0


@dataclass(frozen=True, slots=True)
class HighwayState:
    """What the expert and the oracle read: ego and other vehicles' kinematics, road geometry, limits.

    The road is straight along +x; lateral positions are ``y``. Angles in rad, speeds in m/s.
    """

    ego_pos: np.ndarray  # (2,) centre [m]
    ego_heading: float
    ego_speed: float
    ego_size: tuple[float, float]  # (length, width) [m]
    lane_index: int
    lane_centers: np.ndarray  # (lanes,) y of each lane centre
    road_limits: tuple[float, float]  # (y_min, y_max) of the road edges
    speed_limit: float
    others_pos: np.ndarray  # (n, 2)
    others_vel: np.ndarray  # (n, 2)
    others_heading: np.ndarray  # (n,)
    others_size: np.ndarray  # (n, 2) length, width
    steer_max: float  # steering at action +1 [rad]
    accel_max: float  # acceleration at action +1 [m/s^2]
    max_speed: float
    crashed: bool

    @property
    def lane_center(self) -> float:
        return float(self.lane_centers[self.lane_index])


class HighwayExpert:
    """IDM car-following in the ego lane + cascade lane keeping, read off a :class:`HighwayState`.

    A pure function of the state; the action of the last state seen is kept (keyed by the identity of
    the state object, which is never modified) because a step asks for it up to three times.
    """

    def __init__(self) -> None:
        self._last: tuple[HighwayState, np.ndarray] | None = None

    def __call__(self, state: HighwayState) -> np.ndarray:
        last = self._last
        if last is None or last[0] is not state:
            action = np.array([self.steering(state), self.acceleration(state)], dtype=np.float32)
            last = self._last = (state, action)
        return last[1].copy()  # callers may modify their action

    @staticmethod
    def steering(s: HighwayState) -> float:
        """Normalised steering that brings the ego to the centre of its nearest lane."""
        v = max(s.ego_speed, 5.0)
        error = float(s.ego_pos[1]) - s.lane_center
        lat_speed = min(max(-error / LAT_TAU, -MAX_LAT_SPEED), MAX_LAT_SPEED)
        course = math.asin(lat_speed / v)
        yaw_rate = min(max((course - s.ego_heading) / HEAD_TAU, -MAX_YAW_RATE), MAX_YAW_RATE)
        beta = math.asin(min(max(yaw_rate * s.ego_size[0] / (2.0 * v), -0.9), 0.9))
        delta = math.atan(2.0 * math.tan(beta))
        return min(max(delta / s.steer_max, -1.0), 1.0)

    @staticmethod
    def acceleration(s: HighwayState) -> float:
        """Normalised IDM acceleration behind the nearest vehicle ahead that overlaps the ego's lane."""
        v = s.ego_speed
        free = 1.0 - (max(v, 0.0) / s.speed_limit) ** IDM_DELTA
        acc = IDM_ACC * free
        lead, lead_dx = -1, 0.0  # the nearest other ahead that overlaps the lane (the first of equals)
        ex, ey, lc, width = float(s.ego_pos[0]), float(s.ego_pos[1]), s.lane_center, s.ego_size[1]
        for i, ((x, y), w) in enumerate(zip(s.others_pos.tolist(), s.others_size[:, 1].tolist(), strict=True)):
            dx = x - ex
            if dx > 0.0 and (lead < 0 or dx < lead_dx):
                half = 0.5 * (width + w)
                if abs(y - lc) < half + 1.0 or abs(y - ey) < half + 0.5:
                    lead, lead_dx = i, dx
        if lead >= 0:
            gap = max(lead_dx - 0.5 * (s.ego_size[0] + s.others_size[lead, 0]), 0.1)  # np.float64, as before
            dv = v - float(s.others_vel[lead, 0])
            wanted = IDM_GAP + max(v * IDM_HEADWAY + v * dv / (2.0 * math.sqrt(IDM_ACC * IDM_BRAKE)), 0.0)
            acc = IDM_ACC * (free - (wanted / gap) ** 2)
        return min(max(acc / s.accel_max, -1.0), 1.0)


class HighwayOracle:
    """``C(s, a)``: look-ahead predicts a collision or leaving the road, or ``a`` strays from the expert.

    The others' part of the collision test does not depend on the action; it is kept for the last
    state seen (by identity), so the two calls of a step, C(s, a_n) and C(s, a_h), share it.
    """

    def __init__(self, expert: HighwayExpert, error_span: float = ERROR_SPAN) -> None:
        if not error_span > 1.0:
            raise ValueError(f"highway oracle: error_span must be > 1, got {error_span!r}")
        self.expert = expert
        self.error_span = float(error_span)
        self._last: tuple[HighwayState, np.ndarray, np.ndarray] | None = None

    def __call__(self, state: HighwayState, action: Any) -> bool:
        a = np.asarray(action, dtype=np.float64)
        return self.deviates(state, a) or self.unsafe(state, a)

    def tolerance(self, state: HighwayState) -> np.ndarray:
        """The tolerance box's half widths (normalised steering, acceleration), indexed by STEER, ACCEL."""
        return _TOL

    def deviates(self, state: HighwayState, action: Any) -> bool:
        """True iff ``action`` is outside the tolerance box around the expert's action."""
        e = self.expert(state)
        return abs(float(action[STEER]) - float(e[STEER])) > STEER_TOL or (
            abs(float(action[ACCEL]) - float(e[ACCEL])) > ACCEL_TOL
        )

    def unsafe(self, s: HighwayState, action: Any) -> bool:
        """True iff holding ``action`` for ``LOOKAHEAD_S`` predicts a collision or leaving the road."""
        steer = min(max(float(action[STEER]), -1.0), 1.0) * s.steer_max
        acc = min(max(float(action[ACCEL]), -1.0), 1.0) * s.accel_max
        beta = math.atan(0.5 * math.tan(steer))
        half_len = 0.5 * s.ego_size[0]
        x, y = float(s.ego_pos[0]), float(s.ego_pos[1])
        psi, v, h = s.ego_heading, s.ego_speed, LOOKAHEAD_DT
        y_min, y_max = s.road_limits
        cos, sin, sin_beta, v_max = math.cos, math.sin, math.sin(beta), s.max_speed
        traj, tilt = [], 0.0
        for _ in range(_STEPS):
            x += v * cos(psi + beta) * h
            y += v * sin(psi + beta) * h
            psi += v * sin_beta / half_len * h
            v += acc * h  # then v = min(max(v, 0), v_max), without the calls
            if v < 0.0:
                v = 0.0
            if v > v_max:
                v = v_max
            if not y_min <= y <= y_max:
                return True
            traj.append((x, y, psi))
            if abs(psi) > tilt:
                tilt = abs(psi)
        return self._collides(s, np.array(traj), tilt)

    def _collides(self, s: HighwayState, traj: np.ndarray, tilt: float) -> bool:
        """Do the ego's rectangles along ``traj`` ((K, 3): x, y, heading at t_k; ``tilt`` >= max |heading|)
        overlap the others' (constant velocity) at the same instants? See :func:`_rectangles_overlap`.

        Overlapping rectangles have overlapping axis-aligned bounding boxes, so when no pair of boxes
        (grown by ``_BOX_SLACK``, far above rounding errors) meets, the answer is no -- nearly every step.
        A rectangle (a, b) at heading h has the box (a|cos h| + b|sin h|, a|sin h| + b|cos h|) <=
        (a + b min(|h|, 1), b + a min(|h|, 1)).
        """
        if not len(s.others_pos):
            return False
        if self._last is None or self._last[0] is not s:  # the others' half of the test, per state
            half = 0.5 * s.others_size
            reach = half + np.minimum(np.abs(s.others_heading), 1.0)[:, None] * half[:, ::-1] + _BOX_SLACK
            self._last = (s, s.others_pos + _T * s.others_vel, reach)
        _, pos, reach = self._last
        ae, be = 0.5 * s.ego_size[0], 0.5 * s.ego_size[1]
        tilt = min(tilt, 1.0)
        near = np.abs(pos - traj[:, None, :2]) <= reach + np.array([ae + be * tilt, be + ae * tilt])
        return bool((near[..., 0] & near[..., 1]).any()) and _rectangles_overlap(s, traj)

    def violating_action(self, state: HighwayState, rng: np.random.Generator) -> np.ndarray | None:
        """An action outside the expert's tolerance box (so ``C = 1``), uniform over the ring between that
        box and the box ``error_span`` times larger, clipped to the action space (``math.inf``: the whole
        space). A sloppy input rather than full lock, which at 25 m/s throws the car off the road."""
        e = self.expert(state).astype(np.float64)
        tol = self.tolerance(state)
        span = np.minimum(self.error_span * tol, 2.0)  # the ring is never empty: span > tol
        low, high = np.maximum(e - span, -1.0), np.minimum(e + span, 1.0)
        for _ in range(64):
            a = rng.uniform(low, high)
            if np.any(np.abs(a - e) > tol + 1e-5):  # the margin survives the cast to float32
                return a.astype(np.float32)
        a = e.copy()  # unreachable in practice (>= 75 % of draws land in the ring): the farthest acceleration
        a[ACCEL] = -1.0 if e[ACCEL] > 0.0 else 1.0
        return a.astype(np.float32) if self(state, a) else None


def _rectangles_overlap(s: HighwayState, traj: np.ndarray) -> bool:
    """Separating-axis test of the ego's rectangles along ``traj`` against the others' (constant velocity),
    ignoring those directly behind the ego in its lane or beyond ``_RELEVANT_RANGE``."""
    if not len(s.others_pos):
        return False
    rel = s.others_pos - s.ego_pos
    behind = (rel[:, 0] < 0.0) & (np.abs(rel[:, 1]) < _REAR_LATERAL)
    keep = np.flatnonzero(~behind & (np.abs(rel[:, 0]) < _RELEVANT_RANGE))
    if not len(keep):
        return False
    t = LOOKAHEAD_DT * np.arange(1, len(traj) + 1)
    pos = s.others_pos[keep] + t[:, None, None] * s.others_vel[keep]  # (K, M, 2)
    d = pos - traj[:, None, :2]
    psi = traj[:, 2:3]
    hd = s.others_heading[keep][None, :]
    c, sn = np.abs(np.cos(hd - psi)), np.abs(np.sin(hd - psi))
    ae, be = 0.5 * s.ego_size[0], 0.5 * s.ego_size[1]
    ao, bo = 0.5 * s.others_size[keep, 0], 0.5 * s.others_size[keep, 1]
    ce, se = np.cos(psi), np.sin(psi)
    co, so = np.cos(hd), np.sin(hd)
    dx, dy = d[..., 0], d[..., 1]
    overlap = (
        (np.abs(dx * ce + dy * se) <= ae + ao * c + bo * sn)
        & (np.abs(-dx * se + dy * ce) <= be + ao * sn + bo * c)
        & (np.abs(dx * co + dy * so) <= ao + ae * c + be * sn)
        & (np.abs(-dx * so + dy * co) <= bo + ae * sn + be * c)
    )
    return bool(overlap.any())
