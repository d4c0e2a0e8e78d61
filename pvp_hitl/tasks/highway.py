"""highway-env with continuous steering + acceleration, an IDM / lane-keeping expert and a look-ahead oracle.

Environment: highway-env's ``highway-fast-v0`` class (:class:`HighwayEnvFast`: only the ego checks
collisions) with :class:`ContinuousAction`, configured by :data:`DEFAULT_CONFIG`: 3 lanes, 15 other
vehicles (IDM/MOBIL), ``policy_frequency = simulation_frequency = 10`` Hz (one 0.1 s simulator step
per action), ``duration = 30`` s, i.e. ``max_episode_steps = 300``. Leaving the road ends the episode
(``offroad_terminal``, as out-of-road does in MetaDrive); the ego cannot reverse (speed in [0, 40]
m/s). Keyword overrides are merged into this config (nested dicts key by key). The one change to the
simulator is speed: highway-env builds the Kinematics observation with pandas (~70 % of a step);
:class:`_NumpyKinematics` computes the identical array with numpy. Measured on the 2-core dev machine
(``bench/highway_expert.py``): ~450 ``task.step`` calls/s with the expert driving; ``state()`` ~25-45 us,
expert ~10-25 us (once per state: it is cached), oracle ~25-70 us per call (loaded machine, 2026-12).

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

from typing import Any

import gymnasium as gym
import numpy as np
from highway_env.envs.common.observation import KinematicObservation
from highway_env.envs.highway_env import HighwayEnvFast

from pvp_hitl.tasks.base import Task
from pvp_hitl.tasks.highway_expert import (
    ACCEL,
    ACCEL_TOL,
    ERROR_SPAN,
    LOOKAHEAD_DT,
    LOOKAHEAD_S,
    STEER,
    STEER_TOL,
    HighwayExpert,
    HighwayOracle,
    HighwayState,
)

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
    val_seeds = range(1_000_050, 1_000_100)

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


__all__ = ["ACCEL", "ACCEL_TOL", "DEFAULT_CONFIG", "ERROR_SPAN", "LOOKAHEAD_DT", "LOOKAHEAD_S", "STEER", "STEER_TOL",
           "Highway", "HighwayExpert", "HighwayOracle", "HighwayState"]
