"""``highway``: reach a destination through dense mixed-speed traffic (issue 16), a lane-changing expert.

Environment: the simulator of :mod:`pvp_hitl.tasks.highway.sim` (highway-env's ``highway-fast-v0``,
continuous ``[steering, acceleration]`` at 10 Hz), configured by :data:`DEFAULT_CONFIG`; keyword
overrides are merged into it (nested dicts key by key), so a sweep varies the difficulty knobs:
``lanes_count``, ``vehicles_count``, ``vehicles_density``, ``traffic_speed`` (``[lo, hi]`` m/s: each
other vehicle drives at a speed drawn uniformly from it, its IDM target speed), ``destination`` (m
along the road from the ego's start) and ``duration`` (s; the time limit is ``duration x
policy_frequency`` steps); also ``traffic_lane_change`` (default False: the others keep their lanes,
so slow cars are passed rather than jamming every lane), ``traffic_headstart`` (40 m of free road
ahead of the ego at the start), ``prune_behind`` (others 80 m behind the ego are removed), the
reward weights and ``observation_kind``.

Observation (``observation_kind``): ``"lanes"`` (default), the 22-float lane-structured observation of
:mod:`pvp_hitl.tasks.highway.observation` -- the ego's lane offset, heading, speed and road position, and for the
lanes left of, at and right of the ego's the gap, speed difference and inverse time to collision of
its leader and follower -- or ``"kinematics"``, highway-env's 35-float Kinematics rows of
``highway-easy`` (the observation of this task until the lane observation was measured to make the
expert learnable: see that module). How the defaults were chosen: ``bench/README.md``.

Success: the ego's centre travels ``destination`` metres along the road with no crash and without leaving the
road; the episode then terminates. ``route_completion`` is the fraction of ``destination`` covered (clipped to
[0, 1]). A crash or leaving the road terminates the episode (cost 1.0); reaching the time limit first is a
failure, so a car that stops or crawls fails. The default destination is set so that the expert arrives in about
three quarters of the time limit, while a braking car never arrives and the lane-keeping IDM expert of
``highway-easy``, which never overtakes, arrives in about half of the test episodes (measured by
``bench/diagnostics/highway_expert.py``; the numbers: ``bench/README.md``, "The task modules' measured
numbers").

Reward (the RL baselines' only signal; the PVP novice never sees it): ``progress_reward x dx /
destination`` per step (dx: the metres gained along the road; so the route is worth
``progress_reward`` in total and discounting favours arriving early), plus ``arrival_reward`` on
arriving, minus ``crash_penalty`` on a crash or leaving the road (which also forfeits the rest of the
route's progress reward).

Expert (:class:`~pvp_hitl.tasks.highway.lane_change.LaneChangeExpert`): IDM car following plus MOBIL-style
lane changes (safety: gaps to the target lane's leader and follower, bounded braking; incentive: IDM
acceleration gain >= ``GAIN_MIN``). Oracle (:class:`~pvp_hitl.tasks.highway.lane_change.LaneChangeOracle`):
``C(s, a) = 1`` iff the 1 s look-ahead of ``highway-easy`` (bicycle model under constant ``a``, others
at constant velocity) predicts a collision or leaving the road, or ``a`` deviates from the expert's
intent. Deviation rule: the oracle *accepts* every safe lane whose MOBIL gain is within ``GAIN_SLACK``
of the expert's chosen lane -- so a safe lane choice the expert would also accept (staying behind a
car it would barely gain from passing, or passing on the other side) is not flagged -- and ``a``
deviates iff it is outside the tolerance box (steering ``STEER_TOL_RAD`` = 0.05 rad, acceleration
``ACCEL_TOL`` = 0.5 of ``highway-easy``) of the expert's action for every accepted lane. When the
current lane is not accepted (the expert insists on leaving it, e.g. closing on a much slower car with
a free lane beside), the steering tolerance towards staying shrinks to ``INTENT_TOL_RAD`` (0.0236 rad):
the first steering of a lane change is within ``STEER_TOL_RAD`` of lane keeping at highway speed, so
the wider box could not tell the two apart.

Steering range (``action.steering_range``, default +-``STEERING_RANGE`` = 0.15 rad, 8.6 deg; highway-easy keeps
highway-env's +-pi/4): at 20-30 m/s the expert steers within about +-0.06 rad (a lane change), so with +-pi/4
every useful steering lies within +-0.08 of the normalised range, which a critic can hardly resolve and an
exploration noise of 0.1 turns into swerves (PVP's test success at both ranges: ``bench/README.md``, "The task
modules' measured numbers"). The expert is the same in physical terms: its steering is normalised by the range.
"""

from __future__ import annotations

import copy
from typing import Any

import gymnasium as gym
import numpy as np

from pvp_hitl.tasks.highway.easy import DEFAULT_CONFIG as EASY_CONFIG
from pvp_hitl.tasks.highway.easy import HighwayEasy
from pvp_hitl.tasks.highway.lane_change import LaneChangeExpert, LaneChangeOracle
from pvp_hitl.tasks.highway.observation import LANE_OBS_SIZE, lane_observation
from pvp_hitl.tasks.highway.sim import HighwayBase

STEERING_RANGE = 0.15  # [rad] steering at action +-1 (highway-env's default, pi/4, is highway-easy's)

DEFAULT_CONFIG: dict[str, Any] = {
    **copy.deepcopy(EASY_CONFIG),
    "action": {**EASY_CONFIG["action"], "steering_range": [-STEERING_RANGE, STEERING_RANGE]},
    "lanes_count": 3,
    "vehicles_count": 30,
    "vehicles_density": 0.6,
    "traffic_speed": [10.0, 20.0],
    "traffic_lane_change": False,
    "destination": 520.0,
    "duration": 30,
    "progress_reward": 10.0,
    "arrival_reward": 5.0,
    "crash_penalty": 5.0,
    "traffic_headstart": 40.0,
    "prune_behind": 80.0,
    "fast_road": True,
    "observation_kind": "lanes",
}
TASK_KEYS = frozenset({"traffic_speed", "traffic_lane_change", "prune_behind", "traffic_headstart", "fast_road",
                       "destination", "progress_reward", "arrival_reward", "crash_penalty", "observation_kind"})


class Highway(HighwayBase):
    """Reach ``destination`` m along a highway in dense mixed-speed traffic (see the module doc)."""

    id = "highway"
    DEFAULT_CONFIG = DEFAULT_CONFIG
    TASK_KEYS = TASK_KEYS

    def _validate(self, config: dict[str, Any]) -> None:
        dest = config["destination"]
        if not (isinstance(dest, int | float) and np.isfinite(dest) and dest > 0):
            raise ValueError(f"highway: destination must be a positive number of metres, got {dest!r}")
        speeds = config["traffic_speed"]
        try:
            lo, hi = (float(x) for x in speeds)
        except (TypeError, ValueError):
            raise ValueError(f"highway: traffic_speed must be [lo, hi] in m/s, got {speeds!r}") from None
        if not 0.0 <= lo <= hi:
            raise ValueError(f"highway: traffic_speed must satisfy 0 <= lo <= hi, got {speeds!r}")
        kind = config["observation_kind"]
        if kind not in ("lanes", "kinematics"):
            raise ValueError(f"highway: observation_kind must be 'lanes' or 'kinematics', got {kind!r}")
        for key in ("lanes_count", "vehicles_count"):
            if not isinstance(config[key], int) or config[key] < (1 if key == "lanes_count" else 0):
                raise ValueError(f"highway: {key} must be a {'positive' if key == 'lanes_count' else 'non-negative'}"
                                 f" integer, got {config[key]!r}")
        if not config["vehicles_density"] > 0:
            raise ValueError(f"highway: vehicles_density must be positive, got {config['vehicles_density']!r}")
        for key in ("progress_reward", "arrival_reward", "crash_penalty"):
            if not np.isfinite(config[key]):
                raise ValueError(f"highway: {key} must be finite, got {config[key]!r}")

    def _setup(self) -> None:
        self.expert = LaneChangeExpert()
        self.oracle = LaneChangeOracle(self.expert)
        self.destination = float(self.config["destination"])
        self._x0 = self._x = 0.0
        self._lanes = self.config["observation_kind"] == "lanes"
        self.env.task_reward, self.env.task_observation = True, self._lanes  # highway-env's are not read
        if self._lanes:
            self.observation_space = gym.spaces.Box(-1.0, 1.0, shape=(LANE_OBS_SIZE,), dtype=np.float32)

    def _reset(self, seed: int | None) -> tuple[np.ndarray, dict]:
        obs, info = super()._reset(seed)
        self._x0 = self._x = float(self.env.vehicle.position[0])
        return self._observe(obs), info

    def _observe(self, kinematics: np.ndarray) -> np.ndarray:
        """The observation of ``observation_kind``: the lane observation, or highway-env's Kinematics."""
        return lane_observation(self.state()) if self._lanes else self._flat(kinematics)

    def _step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        obs, _, terminated, env_info, crashed, offroad, cost = self._advance(action)
        x = float(self.env.vehicle.position[0])
        dx, self._x = x - self._x, x
        covered = (x - self._x0) / self.destination
        arrived = covered >= 1.0 and not self._had_cost
        terminated = terminated or arrived
        truncated = not terminated and self._t >= self.max_episode_steps
        cfg = self.config
        reward = cfg["progress_reward"] * dx / self.destination + cfg["arrival_reward"] * arrived
        reward -= cfg["crash_penalty"] * cost
        info = {
            "cost": cost,
            "success": arrived,
            "route_completion": min(max(covered, 0.0), 1.0),
            "crashed": crashed,
            "offroad": offroad,
            "speed": float(env_info["speed"]),
        }
        return self._observe(obs), float(reward), terminated, truncated, info


__all__ = ["DEFAULT_CONFIG", "TASK_KEYS", "Highway", "HighwayEasy"]
