"""The highway-env simulator shared by the highway tasks (see :mod:`pvp_hitl.tasks.highway`).

:class:`_FastHighwayEnv` is highway-env's ``highway-fast-v0`` (only the ego checks collisions) whose
Kinematics observation is computed with numpy (:class:`_NumpyKinematics`, the identical array; highway-env
builds it with pandas) and which, when its config sets ``traffic_speed = [lo, hi]``, gives every other
vehicle a speed and IDM target speed drawn uniformly from that range (from the env's own generator,
so a seed fixes the scene) and places them ``traffic_headstart`` m farther ahead (highway-env puts
the first one ~1/density x 16 m ahead of an ego at 25 m/s: unavoidable at density 2 behind a slow
car). ``prune_behind`` removes, before each step, the others more than that many metres behind the
ego (they cannot reach it unless it nearly stops; it sees only ahead); ``traffic_lane_change = False``
makes the others keep their lanes. Each of these options is off by default (``highway-easy``).
``fast_road`` (on by default; ``False``: highway-env's own ``Road``) simulates on
:class:`~pvp_hitl.tasks.highway.fast_road.FastRoad`: the same vehicles' positions, speeds, headings and lanes,
bit for bit, in a fraction of the CPU time (``bench/perf/highway_sim_speed.py``). A task that reads neither
highway-env's reward nor its Kinematics array sets ``task_reward`` / ``task_observation`` on the env, which then
skips them.
:class:`HighwayBase` is the part of a highway :class:`Task` that does not depend on the task's success
rule: config merging and validation, spaces, reset, ``state()``.
"""

from __future__ import annotations

import os
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from highway_env.envs.common.observation import KinematicObservation
from highway_env.envs.highway_env import HighwayEnvFast
from highway_env.road.road import RoadNetwork

from pvp_hitl.tasks.base import Task, unknown_options
from pvp_hitl.tasks.highway.expert import ACCEL, STEER, HighwayState
from pvp_hitl.tasks.highway.fast_road import FastRoad

_FAST_FEATURES = {"presence", "x", "y", "vx", "vy", "heading", "cos_h", "sin_h"}


class _NumpyKinematics(KinematicObservation):
    """highway-env's Kinematics observation computed with numpy instead of pandas (same values)."""

    def observe(self) -> np.ndarray:
        if getattr(self.env, "task_observation", False):
            return np.zeros((self.vehicles_count, len(self.features)), dtype=np.float32)  # unused: not computed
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
        return obs.astype(np.float32)  # self.space().dtype, without building a Box each step


class _FastHighwayEnv(HighwayEnvFast):
    """``highway-fast-v0`` with the numpy Kinematics observation and optional mixed traffic speeds."""

    task_observation = False  # True: the task builds its own observation; the Kinematics array is left zero
    task_reward = False  # True: the task computes its own reward; highway-env's (and info["rewards"]) is skipped

    def _reward(self, action) -> float:
        return 0.0 if self.task_reward else super()._reward(action)

    def _info(self, obs, action=None) -> dict:
        if not self.task_reward:
            return super()._info(obs, action)
        return {"speed": self.vehicle.speed, "crashed": self.vehicle.crashed, "action": action}

    @classmethod
    def default_config(cls) -> dict:
        cfg = super().default_config()
        cfg["traffic_speed"] = None  # None: highway-env's own speeds (0.7-0.8 x the speed limit)
        cfg["traffic_headstart"] = 0.0  # [m] the others are placed this much farther ahead of the ego
        cfg["traffic_lane_change"] = True  # False: the others keep their lanes (IDM only, no MOBIL)
        cfg["prune_behind"] = None  # [m] others farther behind the ego are removed (None: never)
        cfg["fast_road"] = True  # True: fast_road's FastRoad (same results); False: highway-env's Road
        return cfg

    def step(self, action):
        behind = self.config.get("prune_behind")
        if behind is not None and self.road is not None:
            limit = float(self.vehicle.position[0]) - float(behind)
            self.road.vehicles = [v for v in self.road.vehicles if v is self.vehicle or v.position[0] >= limit]
        return super().step(action)

    def _create_road(self) -> None:
        if not self.config.get("fast_road"):
            return super()._create_road()
        self.road = FastRoad(
            network=RoadNetwork.straight_road_network(self.config["lanes_count"], speed_limit=30),
            np_random=self.np_random, record_history=self.config["show_trajectories"],
            neighbour_vehicles_connected_lanes=self.config["neighbour_vehicles_connected_lanes"],
        )

    def define_spaces(self) -> None:
        super().define_spaces()
        cfg = self.config["observation"]
        if cfg["type"] == "Kinematics":
            self.observation_type = _NumpyKinematics(self, **cfg)
            self.observation_space = self.observation_type.space()

    def _create_vehicles(self) -> None:
        super()._create_vehicles()
        speeds = self.config.get("traffic_speed")
        if speeds is None:
            return  # no draw from the generator: highway-env's scene, unchanged
        lo, hi = speeds
        shift = np.array([float(self.config.get("traffic_headstart", 0.0)), 0.0])
        for vehicle in self.road.vehicles:
            if vehicle not in self.controlled_vehicles:
                vehicle.speed = vehicle.target_speed = float(self.np_random.uniform(lo, hi))
                vehicle.position = vehicle.position + shift
                if not self.config.get("traffic_lane_change", True):
                    vehicle.enable_lane_change = False


def _merge(base: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    out = {k: dict(v) if isinstance(v, dict) else v for k, v in base.items()}
    for key, val in overrides.items():
        out[key] = {**out[key], **val} if isinstance(val, dict) and isinstance(out.get(key), dict) else val
    return out


class HighwayBase(Task):
    """A highway task without its success rule and expert: subclasses set :attr:`DEFAULT_CONFIG`,
    :attr:`TASK_KEYS` (config keys of the task, not of highway-env), ``expert``/``oracle`` in
    :meth:`_setup`, and implement ``_step``. Both highway tasks share the seed splits below."""

    train_seeds = range(0, 100_000)
    test_seeds = range(1_000_000, 1_000_050)
    val_seeds = range(1_000_050, 1_000_100)
    discrete = False
    throttle_axis = ACCEL  # [steering, acceleration]: a no-brake human keeps acceleration >= 0
    DEFAULT_CONFIG: ClassVar[dict[str, Any]]
    TASK_KEYS: ClassVar[frozenset[str]] = frozenset()

    @property
    def render_fps(self) -> int:
        return int(self.config["policy_frequency"])

    def __init__(self, *, render_mode: str | None = None, **config_overrides: Any) -> None:
        super().__init__(render_mode)  # validates render_mode (None or "rgb_array")
        self.config = self._config(config_overrides)
        act = self.config["action"]
        if act.get("type") != "ContinuousAction" or not (act.get("longitudinal", True) and act.get("lateral", True)):
            raise ValueError(f"{self.id}: the action must be ContinuousAction with steering and acceleration")
        sim_hz, pol_hz = self.config["simulation_frequency"], self.config["policy_frequency"]
        if sim_hz % pol_hz:
            raise ValueError(f"{self.id}: simulation_frequency {sim_hz} is not a multiple of policy_frequency {pol_hz}")
        self._validate(self.config)
        if render_mode == "rgb_array" and os.environ.get("SDL_VIDEODRIVER") == "dummy":
            # SDL's dummy driver (what a headless user sets) gives highway-env's surfaces all-black frames;
            # its offscreen driver renders them (measured: pygame-ce 2.5.8, SDL 2.32). Only for rgb_array:
            # a window cannot open under dummy anyway.
            os.environ["SDL_VIDEODRIVER"] = "offscreen"
        self.env = _FastHighwayEnv(config=self.config, render_mode=render_mode)
        self.max_episode_steps = int(round(self.config["duration"] * pol_hz))
        obs = self.config["observation"]
        bounded = (obs["type"] == "Kinematics" and obs.get("normalize", True) and obs.get("clip", True)
                   and set(obs.get("features", KinematicObservation.FEATURES)) <= _FAST_FEATURES - {"heading"})
        bound = 1.0 if bounded else np.inf  # normalised and clipped Kinematics features lie in [-1, 1]
        size = int(np.prod(self.env.observation_space.shape))
        self.observation_space = gym.spaces.Box(-bound, bound, shape=(size,), dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self._t, self._had_cost = 0, False
        self._setup()

    @classmethod
    def _config(cls, overrides: dict[str, Any]) -> dict[str, Any]:
        """The task's config with ``overrides`` (its options: highway-env's config keys and :attr:`TASK_KEYS`)."""
        unknown_options(cls.id, overrides, set(HighwayEnvFast.default_config()) | cls.TASK_KEYS)
        return _merge(cls.DEFAULT_CONFIG, overrides)

    @classmethod
    def check_options(cls, options: dict[str, Any]) -> int | None:
        """Known keys; the time limit ``duration × policy_frequency``."""
        config = cls._config(options)
        duration, hz = config["duration"], config["policy_frequency"]
        if not all(isinstance(v, int | float) and not isinstance(v, bool) and v > 0 for v in (duration, hz)):
            raise ValueError(f"task {cls.id!r}: task_options duration and policy_frequency must be positive "
                             f"numbers, got {duration!r} and {hz!r}")
        return int(round(duration * hz))

    def _validate(self, config: dict[str, Any]) -> None:
        """Raise ValueError for a bad value of a task key (none by default)."""

    def _setup(self) -> None:
        """Set ``self.expert`` and ``self.oracle``."""
        raise NotImplementedError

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

    def hud(self, state: HighwayState) -> str:
        """The ego's speed, for a real human's HUD."""
        return f"speed {state.ego_speed:.1f} m/s ({state.ego_speed * 3.6:.0f} km/h)"

    def _advance(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, dict, bool, bool, float]:
        """Step highway-env with a task action ``[steering, acceleration]``: (observation, reward,
        terminated, info of highway-env, crashed, off-road, cost); counts the step and the cost."""
        env_action = np.array([action[ACCEL], action[STEER]], dtype=np.float32)  # highway-env order
        obs, reward, terminated, _, env_info = self.env.step(env_action)
        self._t += 1
        ego = self.env.vehicle
        crashed, offroad = bool(ego.crashed), not ego.on_road
        cost = float(crashed or offroad)
        self._had_cost |= cost > 0.0
        return obs, float(reward), bool(terminated), env_info, crashed, offroad, cost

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

    def screen_pose(self, state: HighwayState) -> tuple[float, float, float] | None:
        """highway-env's viewer keeps the ego at ``centering_position``; the road runs to the right."""
        x, y = self.env.unwrapped.config.get("centering_position", (0.3, 0.5))
        return float(x), float(y), float(state.ego_heading)

    def close(self) -> None:
        self.env.close()

    @staticmethod
    def _flat(obs: np.ndarray) -> np.ndarray:
        return np.asarray(obs, dtype=np.float32).reshape(-1)
