"""Device profiles: how the paper's input devices distort a continuous expert action (appendix E, Table 4).

Each profile is a small stateful filter ``profile(action) -> action`` over the normalised action
space [-1, 1]^k, reset at the start of every episode:

* ``keyboard`` — quantised and incremental: a key held moves each axis toward the target by a fixed
  increment (``step`` = 0.25) per control step, so outputs lie on a grid of multiples of the increment
  and lag behind fast changes.
* ``gamepad`` — saturating: the stick's gain (2.0) pushes values to the extremes, clipped at ±1,
  with a small dead zone (0.05) around the centre.
* ``wheel`` — smooth, low noise: an exponential moving average (α = 0.5) of the target plus a small
  Gaussian noise (σ = 0.02).

Discrete tasks take no profile: the simulated human raises an error if one is asked for there.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Profile:
    """Base class: the identity filter."""

    name: str = "none"

    def reset(self) -> None:
        """Forget the previous action (start of an episode)."""

    def __call__(self, action: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        return action


@dataclass
class Keyboard(Profile):
    name: str = "keyboard"
    increment: float = 0.25
    _held: np.ndarray | None = field(default=None, repr=False)

    def reset(self) -> None:
        self._held = None

    def __call__(self, action: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        target = np.round(np.asarray(action, dtype=np.float32) / self.increment) * self.increment
        if self._held is None:
            self._held = np.zeros_like(target)
        delta = np.clip(target - self._held, -self.increment, self.increment)
        self._held = np.clip(self._held + delta, -1.0, 1.0).astype(np.float32)
        return self._held.copy()


@dataclass
class Gamepad(Profile):
    name: str = "gamepad"
    gain: float = 2.0
    dead_zone: float = 0.05

    def __call__(self, action: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        a = np.asarray(action, dtype=np.float32)
        out = np.clip(a * self.gain, -1.0, 1.0)
        out[np.abs(a) < self.dead_zone] = 0.0
        return out.astype(np.float32)


@dataclass
class Wheel(Profile):
    name: str = "wheel"
    alpha: float = 0.5
    noise: float = 0.02
    _last: np.ndarray | None = field(default=None, repr=False)

    def reset(self) -> None:
        self._last = None

    def __call__(self, action: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        a = np.asarray(action, dtype=np.float32)
        smooth = a if self._last is None else self.alpha * a + (1 - self.alpha) * self._last
        self._last = smooth
        noisy = smooth + rng.normal(0.0, self.noise, size=a.shape)
        return np.clip(noisy, -1.0, 1.0).astype(np.float32)


PROFILES: dict[str, type[Profile]] = {"keyboard": Keyboard, "gamepad": Gamepad, "wheel": Wheel}


def make_profile(name: str | None) -> Profile | None:
    """The profile called ``name`` (None or "" for no profile); raises ValueError if unknown."""
    if name is None or name == "" or name == "none":
        return None
    if name not in PROFILES:
        raise ValueError(f"unknown profile {name!r}; known profiles: {', '.join(sorted(PROFILES))}")
    return PROFILES[name]()
