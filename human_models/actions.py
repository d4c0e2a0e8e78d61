"""A simulated human's action model: what it proposes at a step (docs/design.md, "The human model").

:class:`ActionModel` gives ``a_h`` in this order, one generator for every draw:

1. **ε.** With probability ε (0 out of control) the oracle's ``violating_action``, when one exists.
2. **The intended action.** ``action_noise = "none"``: the expert's action. ``"gaussian"``: the expert's
   action plus σ·z, z ~ N(0, I), per axis, clipped to the action space. ``"teacher"``: mean + std·z from
   the expert's own Gaussian (:func:`expert_gaussian`), clipped to the action space.
3. **The device profile**, if any (not applied to the ε action).
4. **No brake.** The throttle component (``Task.throttle_axis``) is max(0, ·), for every ``a_h``,
   the ε action included: a device without brake cannot brake.

:func:`density_below` is the authors' takeover test (``takeover_rule = "density"``): the expert's Gaussian
density at the novice's action, N(a_n; mean, diag(std²)) with the unclipped mean, below the threshold.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from human_models.params import HumanParams
from human_models.profiles import Profile, make_profile
from human_models.protocol import Expert, StochasticExpert, ViolationOracle


def expert_gaussian(expert: Expert, state: Any, sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """``(mean, std)`` of the expert at ``state``: its own distribution for a :class:`StochasticExpert`,
    else its (deterministic) action with the declared std ``sigma`` on every axis."""
    if isinstance(expert, StochasticExpert):
        mean, std = expert.distribution(state)
        return np.asarray(mean, dtype=np.float64), np.asarray(std, dtype=np.float64)
    mean = np.asarray(expert(state), dtype=np.float64)
    return mean, np.full(mean.shape, float(sigma))


def check_declared_std(expert: Expert, sigma: float, what: str) -> None:
    """Refuse σ = 0 where ``what`` needs the Gaussian of a deterministic expert (σ is its declared std)."""
    if not isinstance(expert, StochasticExpert) and not sigma > 0:
        raise ValueError(f"action_sigma must be > 0 for {what}: the expert is deterministic and action_sigma is "
                         f"its declared std, got {sigma!r}")


def log_density(action: Any, mean: np.ndarray, std: np.ndarray) -> float:
    """log N(action; mean, diag(std²)), summed over the axes."""
    z = (np.asarray(action, dtype=np.float64) - mean) / std
    return float(-0.5 * (z @ z) - np.log(std).sum() - 0.5 * mean.size * math.log(2 * math.pi))


def density_below(expert: Expert, state: Any, action: Any, sigma: float, threshold: float) -> bool:
    """The "density" trigger: the expert's Gaussian density at ``action`` is below ``threshold``."""
    mean, std = expert_gaussian(expert, state, sigma)
    return log_density(action, mean, std) < math.log(threshold)


class ActionModel:
    """``a_h`` of a simulated human (module docstring). ``bounds`` are the action space's (low, high) and
    ``throttle_axis`` its throttle index (both None on a discrete task)."""

    def __init__(self, expert: Expert, oracle: ViolationOracle, params: HumanParams, *,
                 bounds: tuple[np.ndarray, np.ndarray] | None = None, throttle_axis: int | None = None) -> None:
        self.expert, self.oracle = expert, oracle
        self.noise, self.sigma = params.action_noise, float(params.action_sigma)
        self.no_brake, self.throttle_axis, self.bounds = params.no_brake, throttle_axis, bounds
        if self.noise != "none" and bounds is None:
            raise ValueError(f"action_noise {self.noise!r} needs the task's (continuous) action bounds")
        if self.no_brake and throttle_axis is None:
            raise ValueError("no_brake needs the task's throttle axis (Task.throttle_axis)")
        if self.noise == "teacher":
            check_declared_std(expert, self.sigma, "action_noise 'teacher'")
        self.profile: Profile | None = make_profile(params.profile or None)

    def reset(self) -> None:
        """The start of an episode (the profile forgets its previous action)."""
        if self.profile is not None:
            self.profile.reset()

    def __call__(self, state: Any, rng: np.random.Generator, epsilon: float) -> Any:
        """The proposed action: violating with probability ``epsilon``, else the intended, profiled one."""
        if epsilon > 0 and rng.random() < epsilon:
            bad = self.oracle.violating_action(state, rng)
            if bad is not None:
                return self._brake(bad)
        action = self._intended(state, rng)
        if self.profile is not None:
            action = self.profile(action, rng)
        return self._brake(action)

    def _intended(self, state: Any, rng: np.random.Generator) -> Any:
        if self.noise == "none":
            return self.expert(state)
        if self.noise == "gaussian":
            mean = np.asarray(self.expert(state), dtype=np.float64)
            std = np.full(mean.shape, self.sigma)
        else:
            mean, std = expert_gaussian(self.expert, state, self.sigma)
        low, high = self.bounds
        return np.clip(mean + std * rng.standard_normal(mean.shape), low, high).astype(np.float32)

    def _brake(self, action: Any) -> Any:
        if not self.no_brake or action[self.throttle_axis] >= 0:
            return action
        out = np.array(action, dtype=np.float32)
        out[self.throttle_axis] = 0.0
        return out
