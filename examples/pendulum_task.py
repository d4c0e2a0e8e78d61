"""A user's own task: gymnasium's Pendulum with an energy-shaping expert and a tolerance oracle.

The complete example of docs/tasks.md. Register it and it works everywhere a built-in task does::

    import pvp_hitl
    pvp_hitl.register_task("pendulum", "pendulum_task:Pendulum")   # then "pendulum_task:Pendulum" works too
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from pvp_hitl.tasks import Task

MAX_TORQUE = 2.0  # Pendulum-v1's action bound; our action in [-1, 1] is scaled by it
TOLERANCE = 0.5  # |a - expert(s)| above this (in [-1, 1] units) violates the human's intent


@dataclass(frozen=True)
class PendulumState:
    """What the expert and the oracle read: the angle from upright and the angular velocity."""

    theta: float
    theta_dot: float


class EnergyShapingExpert:
    """Swing up by pumping energy (u ∝ θ̇·(E* − E)), then balance with a PD law near the top."""

    def __call__(self, s: PendulumState) -> np.ndarray:
        if math.cos(s.theta) > 0.85:  # near upright: PD on the angle
            u = -(10.0 * s.theta + 2.0 * s.theta_dot)
        else:  # E = θ̇²/2 − (3g/2)(1 − cos θ) is 0 upright at rest (Pendulum-v1: m = l = 1, g = 10)
            energy = 0.5 * s.theta_dot**2 - 15.0 * (1 - math.cos(s.theta))
            u = -0.5 * energy * np.sign(s.theta_dot or 1.0)
        return np.array([np.clip(u / MAX_TORQUE, -1, 1)], dtype=np.float32)


class ToleranceOracle:
    """C(s, a) = 1 iff the torque strays from the expert's by more than :data:`TOLERANCE`."""

    def __init__(self, expert: EnergyShapingExpert) -> None:
        self.expert = expert

    def __call__(self, state: PendulumState, action: Any) -> bool:
        return bool(abs(float(np.asarray(action)[0]) - float(self.expert(state)[0])) > TOLERANCE)

    def violating_action(self, state: PendulumState, rng: np.random.Generator) -> np.ndarray | None:
        good = float(self.expert(state)[0])
        bad = [x for x in (good - TOLERANCE - 0.25, good + TOLERANCE + 0.25) if -1 <= x <= 1]
        return np.array([bad[int(rng.integers(len(bad)))]], dtype=np.float32) if bad else None


class Pendulum(Task):
    """Pendulum-v1 (200 steps): success = upright (cos θ > 0.95) at the last step; no safety cost."""

    id = "pendulum"
    discrete = False
    train_seeds = range(0, 10_000)
    val_seeds = range(10_000, 10_050)
    test_seeds = range(20_000, 20_050)

    def __init__(self, *, render_mode: str | None = None) -> None:
        super().__init__(render_mode=render_mode)
        self.env = gym.make("Pendulum-v1", render_mode=render_mode)
        self.observation_space = self.env.observation_space
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.expert = EnergyShapingExpert()
        self.oracle = ToleranceOracle(self.expert)
        self.max_episode_steps = 200
        self._obs: np.ndarray | None = None

    def state(self) -> PendulumState:
        theta, theta_dot = self.env.unwrapped.state
        return PendulumState(float(math.atan2(math.sin(theta), math.cos(theta))), float(theta_dot))

    def render(self) -> np.ndarray | None:
        return self.env.render() if self.render_mode == "rgb_array" else None

    def close(self) -> None:
        self.env.close()

    def _reset(self, seed: int | None) -> tuple[Any, dict]:
        self._obs, info = self.env.reset(seed=seed)
        return self._obs, info

    def _step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
        obs, reward, terminated, truncated, info = self.env.step(np.asarray(action, dtype=np.float32) * MAX_TORQUE)
        upright = (1 + float(obs[0])) / 2  # 1 at the top, 0 at the bottom
        info = {**info, "cost": 0.0, "success": bool(truncated and obs[0] > 0.95), "route_completion": upright}
        return obs, float(reward), terminated, truncated, info
