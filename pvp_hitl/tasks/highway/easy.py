"""``highway-easy``: the first highway task (kept as it was), an IDM lane-keeping expert, a look-ahead oracle.

This is the task that was ``highway`` before issue 16, unchanged: same config, success rule, expert,
oracle and scenes for a seed. The default ``highway`` task is now :mod:`pvp_hitl.tasks.highway`.

Environment: highway-env's ``highway-fast-v0`` class (:class:`HighwayEnvFast`: only the ego checks
collisions) with :class:`ContinuousAction`, configured by :data:`DEFAULT_CONFIG`: 3 lanes, 15 other
vehicles (IDM/MOBIL), ``policy_frequency = simulation_frequency = 10`` Hz (one 0.1 s simulator step
per action), ``duration = 30`` s, i.e. ``max_episode_steps = 300``. Leaving the road ends the episode
(``offroad_terminal``, as out-of-road does in MetaDrive); the ego cannot reverse (speed in [0, 40]
m/s). Keyword overrides are merged into this config (nested dicts key by key). The changes to the
simulator are for speed only, with identical results: highway-env builds the Kinematics observation
with pandas, :class:`~pvp_hitl.tasks.highway.sim._NumpyKinematics` computes the same array with numpy; and
the traffic runs on :class:`~pvp_hitl.tasks.highway.fast_road.FastRoad` (issue 29, the same floats as
highway-env's code). The CPU time per step: ``bench/perf/highway_sim_speed.py --task highway-easy`` and
``bench/README.md``, "The task modules' measured numbers".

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

import numpy as np

from pvp_hitl.tasks.highway.expert import HighwayExpert, HighwayOracle
from pvp_hitl.tasks.highway.sim import HighwayBase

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


class HighwayEasy(HighwayBase):
    """highway-fast-v0, 15 vehicles, success = no cost until the time limit (see the module doc)."""

    id = "highway-easy"
    DEFAULT_CONFIG = DEFAULT_CONFIG

    def _setup(self) -> None:
        self.expert = HighwayExpert()
        self.oracle = HighwayOracle(self.expert)

    def _step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        obs, reward, terminated, env_info, crashed, offroad, cost = self._advance(action)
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
