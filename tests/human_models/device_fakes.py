"""Stand-ins the device tests drive the devices with: a MiniGrid-like and a highway-like task (the part of the Task
interface a device uses) and a joystick. A module, not a test file, so that a subprocess can import it by package path
(``tests.human_models.device_fakes``) with only the repository root on its path."""

from __future__ import annotations

import gymnasium as gym
import numpy as np


class FakeDiscreteTask:
    id = "fake-discrete"
    discrete = True

    def __init__(self) -> None:
        self.action_space = gym.spaces.Discrete(7)

    def render(self) -> np.ndarray:
        return np.zeros((64, 64, 3), dtype=np.uint8)

    def hud(self, state) -> str:
        return ""


class FakeContinuousTask:
    """The Task interface the devices use, with highway's Box(-1, 1, (2,)) = [steering, acceleration]."""

    id = "fake-continuous"
    discrete = False

    def __init__(self, *, frame: bool = True) -> None:
        self.action_space = gym.spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        self.frame = frame

    def render(self) -> np.ndarray | None:
        return np.full((50, 200, 3), 120, dtype=np.uint8) if self.frame else None

    def hud(self, state) -> str:
        return f"speed {state:.1f} m/s" if isinstance(state, float) else ""


class FakeJoystick:
    def __init__(self) -> None:
        self.axes = [0.0] * 6
        self.buttons = [0] * 10
        self.hat = (0, 0)

    def get_numaxes(self) -> int:
        return len(self.axes)

    def get_axis(self, i: int) -> float:
        return self.axes[i]

    def get_numbuttons(self) -> int:
        return len(self.buttons)

    def get_button(self, i: int) -> int:
        return self.buttons[i]

    def get_numhats(self) -> int:
        return 1

    def get_hat(self, i: int) -> tuple[int, int]:
        return self.hat
