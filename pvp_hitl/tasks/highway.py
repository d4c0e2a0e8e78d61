"""highway-env with continuous steering + acceleration, an IDM / lane-keeping expert and a look-ahead oracle.

Environment: highway-env's ``highway-fast-v0`` class (:class:`HighwayEnvFast`: only the ego checks
collisions) with :class:`ContinuousAction`, configured by :data:`DEFAULT_CONFIG`: 3 lanes, 15 other
vehicles (IDM/MOBIL), ``policy_frequency = simulation_frequency = 10`` Hz (one 0.1 s simulator step
per action), ``duration = 30`` s, i.e. ``max_episode_steps = 300``. Leaving the road ends the episode
(``offroad_terminal``, as out-of-road does in MetaDrive); the ego cannot reverse (speed in [0, 40]
m/s). Keyword overrides are merged into this config (nested dicts key by key). The one change to the
simulator is speed: highway-env builds the Kinematics observation with pandas (~70 % of a step);
:class:`_NumpyKinematics` computes the identical array with numpy. Measured on the 2-core dev machine
(``bench/highway_expert.py``): ~450 ``task.step`` calls/s with the expert driving (~420/s including
``state()``, expert and oracle); ``state()`` ~35 us, expert ~20-30 us, oracle ~110 us per call.

Action: ``[steering, acceleration]`` in [-1, 1]^2 (indices :data:`STEER`, :data:`ACCEL`: the order of
the paper / MetaDrive, the reverse of highway-env's), mapped linearly to steering in [-pi/4, pi/4]
rad and acceleration in [-5, 5] m/s^2. Observation: the Kinematics features (presence, x, y, vx, vy,
cos_h, sin_h) of the ego and its 4 nearest vehicles ahead, normalised to [-1, 1], flattened (35 floats).

Info of every step: ``cost`` (1.0 when the ego crashes or is off the road), ``crashed``, ``offroad``,
``success`` (True only on the last step of an episode that reaches the time limit without cost),
``route_completion`` (fraction of the time limit elapsed, steps / max_episode_steps) and ``speed``.

Expert (:class:`HighwayExpert`): IDM towards the speed limit behind the nearest vehicle ahead that
overlaps the ego's lane, and a lateral-position -> heading cascade to the nearest lane centre; it
never changes lane. Oracle (:class:`HighwayOracle`): ``C(s, a) = 1`` iff (i) a look-ahead of
:data:`LOOKAHEAD_S` s (the simulator's bicycle model for the ego under constant ``a``; others at
constant velocity; vehicles directly behind the ego in its lane ignored, a rear-end collision being
the follower's doing) predicts overlapping vehicle rectangles or the ego's centre off the road, or
(ii) ``a`` strays from the expert's action by more than :data:`STEER_TOL` in steering or
:data:`ACCEL_TOL` in acceleration (normalised units). At 25 m/s a steering of 0.15 (6.75 deg) yaws
the car at ~0.6 rad/s, so larger deviations are swerves, not style; 0.5 in acceleration is 2.5 m/s^2.
``violating_action`` draws from the ring between the tolerance box and the box :data:`ERROR_SPAN`
times larger (``error_span=math.inf``: the whole action space, mostly near-full lock, which at highway
speed leaves the road in a few steps).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from highway_env.envs.common.observation import KinematicObservation
from highway_env.envs.highway_env import HighwayEnvFast

from pvp_hitl.tasks.base import Task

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

DEFAULT_CONFIG: dict[str, Any] = {
    "observation": {
        "type": "Kinematics",
        "vehicles_count": 5,
        "features": ["presence", "x", "y", "vx", "vy", "cos_h", "sin_h"],
        "absolute": False,
        "normalize": True,
        "clip": True,
        "see_behind": False,
        "order": "sorted",
    },
    "action": {"type": "ContinuousAction", "longitudinal": True, "lateral": True, "speed_range": [0.0, 40.0]},
    "lanes_count": 3,
    "vehicles_count": 15,
    "vehicles_density": 1.0,
    "ego_spacing": 1.5,
    "simulation_frequency": 10,
    "policy_frequency": 10,
    "duration": 30,
    "offroad_terminal": True,
}

_FAST_FEATURES = {"presence", "x", "y", "vx", "vy", "heading", "cos_h", "sin_h"}


class _NumpyKinematics(KinematicObservation):
    """highway-env's Kinematics observation computed with numpy instead of pandas (same values)."""

    def observe(self) -> np.ndarray:
        if not self.env.road or not set(self.features) <= _FAST_FEATURES:
            return super().observe()
        ego = self.observer_vehicle
        close = self.env.road.close_objects_to(
            ego, self.env.PERCEPTION_DISTANCE, count=self.vehicles_count - 1, see_behind=self.see_behind,
            sort=self.order == "sorted", vehicles_only=not self.include_obstacles,
        )
        vehicles = [ego, *close[-self.vehicles_count + 1 :]]
        raw = np.array([(1.0, *v.position, v.speed, v.heading) for v in vehicles], dtype=np.float64)
        cos, sin = np.cos(raw[:, 4]), np.sin(raw[:, 4])
        cols = {"presence": raw[:, 0], "x": raw[:, 1], "y": raw[:, 2], "vx": raw[:, 3] * cos,
                "vy": raw[:, 3] * sin, "heading": raw[:, 4], "cos_h": cos, "sin_h": sin}
        if not self.absolute:
            for key in ("x", "y", "vx", "vy"):
                cols[key][1:] -= cols[key][0]
        if self.normalize:
            cols = self.normalize_obs(cols)  # works on a dict of columns as on a DataFrame
        obs = np.zeros((self.vehicles_count, len(self.features)))
        obs[: len(vehicles)] = np.stack([cols[f] for f in self.features], axis=1)
        if self.order == "shuffled":
            self.env.np_random.shuffle(obs[1:])
        return obs.astype(self.space().dtype)


class _FastHighwayEnv(HighwayEnvFast):
    """``highway-fast-v0`` whose Kinematics observation is :class:`_NumpyKinematics`."""

    def define_spaces(self) -> None:
        super().define_spaces()
        cfg = self.config["observation"]
        if cfg["type"] == "Kinematics":
            self.observation_type = _NumpyKinematics(self, **cfg)
            self.observation_space = self.observation_type.space()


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
            gap = max(lead_dx - 0.5 * (s.ego_size[0] + float(s.others_size[lead, 0])), 0.1)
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
            v += acc * h  # then clipped to [0, v_max], as min(max(v, 0), v_max) would
            if v < 0.0:
                v = 0.0
            elif v > v_max:
                v = v_max
            if not y_min <= y <= y_max:
                return True
            traj.append((x, y, psi))
            if abs(psi) > tilt:
                tilt = abs(psi)
        return len(s.others_pos) > 0 and self._boxes_meet(s, traj, tilt) and _separated_axes_overlap(s, np.array(traj))

    def _boxes_meet(self, s: HighwayState, traj: list[tuple[float, float, float]], tilt: float) -> bool:
        """Necessary condition for a collision: the axis-aligned bounding boxes of the ego along ``traj``
        and of some other at the same instant overlap (grown by ``_BOX_SLACK``, far above rounding errors;
        ``tilt`` >= max |ego heading|). Cheap, and false on nearly every step."""
        if self._last is None or self._last[0] is not s:
            half = 0.5 * s.others_size  # an other's box: ao|cos h| + bo|sin h| <= ao + bo min(|h|, 1), ...
            reach = half + np.minimum(np.abs(s.others_heading), 1.0)[:, None] * half[:, ::-1] + _BOX_SLACK
            self._last = (s, s.others_pos + _T * s.others_vel, reach)
        _, pos, reach = self._last
        ae, be = 0.5 * s.ego_size[0], 0.5 * s.ego_size[1]
        tilt = min(tilt, 1.0)
        near = np.abs(pos - np.array(traj)[:, None, :2]) <= reach + np.array([ae + be * tilt, be + ae * tilt])
        return bool((near[..., 0] & near[..., 1]).any())

    def violating_action(self, state: HighwayState, rng: np.random.Generator) -> np.ndarray | None:
        """An action outside the expert's tolerance box (so ``C = 1``), uniform over the ring between that
        box and the box ``error_span`` times larger, clipped to the action space (``math.inf``: the whole
        space). A sloppy input rather than full lock, which at 25 m/s throws the car off the road."""
        e = self.expert(state).astype(np.float64)
        tol = _TOL
        span = np.minimum(self.error_span * tol, 2.0)  # the ring is never empty: span > tol
        low, high = np.maximum(e - span, -1.0), np.minimum(e + span, 1.0)
        for _ in range(64):
            a = rng.uniform(low, high)
            if np.any(np.abs(a - e) > tol + 1e-5):  # the margin survives the cast to float32
                return a.astype(np.float32)
        a = e.copy()  # unreachable in practice (>= 75 % of draws land in the ring): the farthest acceleration
        a[ACCEL] = -1.0 if e[ACCEL] > 0.0 else 1.0
        return a.astype(np.float32) if self(state, a) else None


def _separated_axes_overlap(s: HighwayState, traj: np.ndarray) -> bool:
    """Separating-axis test of the ego's predicted rectangles against the others' (constant velocity),
    ignoring those directly behind the ego in its lane or beyond ``_RELEVANT_RANGE``: the exact test."""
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


def _merge(base: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    out = {k: dict(v) if isinstance(v, dict) else v for k, v in base.items()}
    for key, val in overrides.items():
        out[key] = {**out[key], **val} if isinstance(val, dict) and isinstance(out.get(key), dict) else val
    return out


class Highway(Task):
    """highway-fast-v0, continuous ``[steering, acceleration]``, Kinematics observation (see the module doc)."""

    id = "highway"
    discrete = False
    train_seeds = range(0, 100_000)
    test_seeds = range(1_000_000, 1_000_050)

    def __init__(self, *, render_mode: str | None = None, **config_overrides: Any) -> None:
        super().__init__(render_mode)  # validates render_mode (None or "rgb_array")
        unknown = sorted(set(config_overrides) - set(_FastHighwayEnv.default_config()))
        if unknown:
            raise ValueError(f"highway: unknown config keys {unknown}")
        self.config = _merge(DEFAULT_CONFIG, config_overrides)
        act = self.config["action"]
        if act.get("type") != "ContinuousAction" or not (act.get("longitudinal", True) and act.get("lateral", True)):
            raise ValueError("highway: the action must be ContinuousAction with steering and acceleration")
        sim_hz, pol_hz = self.config["simulation_frequency"], self.config["policy_frequency"]
        if sim_hz % pol_hz:
            raise ValueError(f"highway: simulation_frequency {sim_hz} is not a multiple of policy_frequency {pol_hz}")
        self.env = _FastHighwayEnv(config=self.config, render_mode=render_mode)
        self.max_episode_steps = int(round(self.config["duration"] * pol_hz))
        obs = self.config["observation"]
        bounded = (obs["type"] == "Kinematics" and obs.get("normalize", True) and obs.get("clip", True)
                   and set(obs.get("features", KinematicObservation.FEATURES)) <= _FAST_FEATURES - {"heading"})
        bound = 1.0 if bounded else np.inf  # normalised and clipped Kinematics features lie in [-1, 1]
        size = int(np.prod(self.env.observation_space.shape))
        self.observation_space = gym.spaces.Box(-bound, bound, shape=(size,), dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.expert = HighwayExpert()
        self.oracle = HighwayOracle(self.expert)
        self._t = 0
        self._had_cost = False
        self._static = self._road_constants()

    def _reset(self, seed: int | None) -> tuple[np.ndarray, dict]:
        obs, _ = self.env.reset(seed=seed)
        self._t, self._had_cost = 0, False
        self._static = self._road_constants()
        info = {"cost": 0.0, "success": False, "route_completion": 0.0, "crashed": False, "offroad": False}
        return self._flat(obs), info

    def _road_constants(self) -> dict[str, Any]:
        lanes = self.env.road.network.all_side_lanes(self.env.vehicle.lane_index)
        lane_objs = [self.env.road.network.get_lane(i) for i in lanes]
        centers = np.array([lane.position(0.0, 0.0)[1] for lane in lane_objs])
        half_w = 0.5 * lane_objs[0].width_at(0.0)
        act = self.env.action_type
        ego = self.env.vehicle
        return dict(
            ego_size=(float(ego.LENGTH), float(ego.WIDTH)), lane_centers=centers,
            road_limits=(float(centers.min() - half_w), float(centers.max() + half_w)),
            speed_limit=float(lane_objs[0].speed_limit or 30.0), steer_max=float(act.steering_range[1]),
            accel_max=float(act.acceleration_range[1]), max_speed=float(ego.MAX_SPEED),
        )

    def _step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        env_action = np.array([action[ACCEL], action[STEER]], dtype=np.float32)  # highway-env order
        obs, reward, terminated, _, env_info = self.env.step(env_action)
        self._t += 1
        ego = self.env.vehicle
        crashed, offroad = bool(ego.crashed), not ego.on_road
        cost = float(crashed or offroad)
        self._had_cost |= cost > 0.0
        terminated = bool(terminated)
        truncated = not terminated and self._t >= self.max_episode_steps
        info = {
            "cost": cost,
            "success": truncated and not self._had_cost,
            "route_completion": min(self._t / self.max_episode_steps, 1.0),
            "crashed": crashed,
            "offroad": offroad,
            "speed": float(env_info["speed"]),
        }
        return self._flat(obs), float(reward), terminated, truncated, info

    def state(self) -> HighwayState:
        ego = self.env.vehicle
        others = [v for v in self.env.road.vehicles if v is not ego]
        raw = np.array([(*v.position.tolist(), float(v.speed), float(v.heading), v.LENGTH, v.WIDTH)
                        for v in others]).reshape(-1, 6)
        vel = raw[:, 2:3] * np.stack([np.cos(raw[:, 3]), np.sin(raw[:, 3])], axis=1)
        lane = ego.lane_index[2] if ego.lane_index else 0
        return HighwayState(
            ego_pos=ego.position.copy(), ego_heading=float(ego.heading), ego_speed=float(ego.speed),
            lane_index=int(lane), others_pos=raw[:, :2], others_vel=vel, others_heading=raw[:, 3],
            others_size=raw[:, 4:6], crashed=bool(ego.crashed), **self._static,
        )

    def render(self) -> np.ndarray | None:
        return self.env.render() if self.render_mode == "rgb_array" else None

    def close(self) -> None:
        self.env.close()

    @staticmethod
    def _flat(obs: np.ndarray) -> np.ndarray:
        return np.asarray(obs, dtype=np.float32).reshape(-1)
