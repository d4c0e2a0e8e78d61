"""The MetaDrive task's state snapshot, its PPO expert and its violation oracle (see :mod:`pvp_hitl.tasks.metadrive`).

Nothing here steps or even touches the simulator: the expert and the oracle read a :class:`MetaDriveState`
only, so they also work on a snapshot that came from a simulator in another process.

Expert (:class:`MetaDriveExpert`): the PPO policy MetaDrive ships in
``metadrive/examples/ppo_expert/expert_weights.npz`` -- an MLP 275 -> 256 -> 256 -> 4 with tanh
activations whose 4 outputs are the mean and the log standard deviation of a diagonal Gaussian over
``[steering, throttle]``. Our own loader reads the three policy layers of the ``.npz``; the forward pass
is the one of MetaDrive's ``numpy_expert.py``. The network reads the expert observation
``MetaDriveState.expert_obs`` (MetaDrive's 259-dim default observation plus the 4 nearest vehicles, 16 floats, with
the two navigation entries MetaDrive's own loader flips for its change of coordinates). The expert's
action is the deterministic mean, clipped to [-1, 1]^2 as MetaDrive clips every action.

Oracle (:class:`MetaDriveOracle`), ``C(s, a) = 1`` iff

1. **the expert finds the action unlikely**: with ``m = clip(mean)`` (the executed mean action), the
   expert's std ``sigma`` and ``d^2 = sum_i ((a_i - m_i) / sigma_i)^2``, the probability mass of the
   expert's Gaussian on actions that are no more likely than ``a`` is ``P[pdf(X) <= pdf(a)] =
   exp(-d^2 / 2)`` (``d^2`` is chi-square with 2 degrees of freedom; in 2-D this tail mass also equals the
   likelihood ratio ``pdf(a) / pdf(m)``). The takeover rule of the paper's authors' simulated human,
   "likelihood of the novice action below 1 - 0.95", is read as this tail mass: ``C = 1`` iff
   ``exp(-d^2/2) < 1 - CONFIDENCE`` (``CONFIDENCE = 0.95``), i.e. ``a`` lies outside the expert's 95 %
   highest-density ellipse, ``d > sqrt(2 ln 20) = 2.448``. (Their code compares the raw density
   ``exp(log_prob(a))`` with 0.05; that threshold depends on the units of the action: with this expert's
   typical std it is a much larger ``d``: ``bench/README.md``, "The task modules' measured numbers".) The
   steering std is small, so without a floor the steering tolerance is a few hundredths -- far stricter than the
   authors' simulated human, whose own PPO expert (``metadrive_pvp_20m_steps.zip`` in
   metadriverse/pvp) has a state-independent std of :data:`AUTHORS_STD` = (0.137, 0.458). The task
   therefore floors the steering std at the authors' 0.137 by default (:data:`DEFAULT_STD_FLOOR`,
   keyword ``std_floor``; 0 restores the raw expert): the steering tolerance is then about +-0.33 and
   danger is left to part 2. Throttle keeps the shipped expert's own std (typically within 2x of the
   authors'): with their 0.458 the ellipse would span the whole throttle range, and a novice
   that never drives off (throttle 0 against the expert's ~+1) would never be corrected; or
2. **MetaDrive's imminent crash / out-of-road**: holding ``a`` for :data:`LOOKAHEAD_S` s on the look-ahead
   model of :mod:`~pvp_hitl.tasks.metadrive.planner` (a kinematic bicycle fitted to MetaDrive's vehicle; every
   other object keeps its velocity) puts the ego's side outside the lateral range of its route (the sampled
   road geometry behind MetaDrive's ``dist_to_left_side`` / ``dist_to_right_side``) or its box
   (+:data:`MARGIN`) on another object's predicted box -- **while the expert's action does not**. An
   accident the expert's own action cannot avoid is not a violation of its intent; so
   ``C(s, expert(s)) = 0`` always.

The oracle works with any expert that has ``distribution(state) -> (mean, std)``: the PPO expert here, or the
task's default teacher (:class:`~pvp_hitl.tasks.metadrive.planner.GuardedTeacher`, a fixed std around its
action). Measurements of both: ``bench/diagnostics/metadrive_expert.py`` and ``bench/README.md``.

``violating_action`` draws the Mahalanobis radius uniformly between the 95 % radius and ``error_span``
times it, in a uniform direction, clipped to the action space (retried until ``C = 1``); with
``error_span = math.inf`` it draws uniformly over the whole action space.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pvp_hitl.tasks.metadrive.planner import DT, contacts, off_road, rollout

AUTHORS_STD = (0.1365, 0.4583)  # exp(log_std) of the authors' simulated-human PPO expert (steer, throttle)
DEFAULT_STD_FLOOR = (AUTHORS_STD[0], 0.0)  # the task's floor on the expert's std: the authors' steering std
CONFIDENCE = 0.95  # takeover when the expert's tail mass of the action is below 1 - CONFIDENCE
ERROR_SPAN = 4.0  # violating_action: Mahalanobis radius drawn in [r95, ERROR_SPAN * r95]
LOOKAHEAD_S = 1.0  # look-ahead of the safety part [s]
MARGIN = 0.3  # added to the ego's half length / width for the oracle's contact test [m]
_LAYERS = ("fc_1", "fc_2", "fc_out")
_FLIPPED = (10, 15)  # navigation entries of the expert observation flipped by MetaDrive's loader


@dataclass(frozen=True, slots=True)
class MetaDriveState:
    """What the expert and the oracle read (world frame, metres, radians, m/s).

    ``road_*``: the route's centre line sampled every ~2 m from a few metres behind the ego to ~40 m ahead,
    with each sample's lateral unit vector and the lateral range ``[road_left, road_right]`` of the road
    in that lane's coordinates; ``others``: every other object within ~40 m, one row each (columns
    ``OX .. OHW`` of :mod:`~pvp_hitl.tasks.metadrive.planner`: position, heading, velocity, half length,
    half width); ``prior_action``: what MetaDrive's ``IDMPolicy`` driving the ego would do (the teacher's prior).
    """

    obs: np.ndarray  # (257,) the task observation (259 with the task's last_action)
    expert_obs: np.ndarray  # (275,) the PPO expert's input
    position: np.ndarray  # (2,)
    heading: float
    speed: float
    size: tuple[float, float]  # (length, width)
    wheelbase: float
    max_steer: float  # wheel angle at steering +1 [rad]
    max_speed: float
    road_points: np.ndarray  # (K, 2)
    road_normals: np.ndarray  # (K, 2)
    road_left: np.ndarray  # (K,)
    road_right: np.ndarray  # (K,)
    others: np.ndarray  # (M, 7)
    prior_action: np.ndarray  # (2,) IDMPolicy's [steering, throttle], clipped


def default_weights_path() -> Path:
    """``expert_weights.npz`` of the installed MetaDrive (found without importing it)."""
    import importlib.util

    spec = importlib.util.find_spec("metadrive")
    if spec is None or not spec.submodule_search_locations:
        raise ImportError("the MetaDrive expert needs the metadrive extra: pip install 'pvp-hitl[metadrive]'")
    return Path(next(iter(spec.submodule_search_locations))) / "examples" / "ppo_expert" / "expert_weights.npz"


class MetaDriveExpert:
    """MetaDrive's shipped PPO expert, deterministic (the clipped Gaussian mean)."""

    obs_dim = 275

    def __init__(self, weights: str | Path | None = None) -> None:
        path = Path(weights) if weights is not None else default_weights_path()
        with np.load(path) as data:
            self.params = [(data[f"default_policy/{n}/kernel"].astype(np.float64),
                            data[f"default_policy/{n}/bias"].astype(np.float64)) for n in _LAYERS]
        if self.params[0][0].shape[0] != self.obs_dim or self.params[-1][0].shape[1] != 4:
            raise ValueError(f"{path}: expected a 275 -> ... -> 4 policy, got {[w.shape for w, _ in self.params]}")
        self._last: tuple[MetaDriveState, np.ndarray, np.ndarray] | None = None

    def distribution(self, state: MetaDriveState) -> tuple[np.ndarray, np.ndarray]:
        """The raw Gaussian ``(mean, std)`` over ``[steering, throttle]`` (mean not clipped)."""
        if self._last is not None and self._last[0] is state:  # the oracle asks several times per step
            return self._last[1], self._last[2]
        x = np.asarray(state.expert_obs, dtype=np.float64)
        (w1, b1), (w2, b2), (w3, b3) = self.params
        out = np.tanh(np.tanh(x @ w1 + b1) @ w2 + b2) @ w3 + b3
        mean, std = out[:2], np.exp(out[2:])
        mean.flags.writeable = std.flags.writeable = False
        self._last = (state, mean, std)
        return mean, std

    def __call__(self, state: MetaDriveState) -> np.ndarray:
        mean, _ = self.distribution(state)
        return np.clip(mean, -1.0, 1.0).astype(np.float32)


def expert_observation(obs275: np.ndarray) -> np.ndarray:
    """MetaDrive's 275-dim lidar-state observation as the PPO expert was trained on it."""
    x = np.array(obs275, dtype=np.float32)
    x[list(_FLIPPED)] = 1.0 - x[list(_FLIPPED)]
    return x


class MetaDriveOracle:
    """``C(s, a)``: outside the expert's 95 % ellipse, or an imminent accident the expert's action avoids."""

    def __init__(self, expert: MetaDriveExpert, *, confidence: float = CONFIDENCE, std_floor: Any = 0.0,
                 error_span: float = ERROR_SPAN) -> None:
        if not 0.0 < confidence < 1.0:
            raise ValueError(f"metadrive oracle: confidence must be in (0, 1), got {confidence!r}")
        floor = np.broadcast_to(np.asarray(std_floor, dtype=np.float64), (2,)).copy()
        if not np.all(floor >= 0.0):
            raise ValueError(f"metadrive oracle: std_floor must be >= 0, got {std_floor!r}")
        if not error_span > 1.0:
            raise ValueError(f"metadrive oracle: error_span must be > 1, got {error_span!r}")
        self.expert, self.confidence, self.std_floor, self.error_span = expert, confidence, floor, float(error_span)
        self.radius = math.sqrt(-2.0 * math.log(1.0 - confidence))  # exp(-r^2/2) = 1 - confidence
        self._last: tuple[MetaDriveState, bool] | None = None

    def __call__(self, state: MetaDriveState, action: Any) -> bool:
        a = np.asarray(action, dtype=np.float64)
        return self.unlikely(state, a) or self.unsafe(state, a)

    # -- 1. the expert's likelihood -----------------------------------------------------------------
    def _gaussian(self, state: MetaDriveState) -> tuple[np.ndarray, np.ndarray]:
        mean, std = self.expert.distribution(state)
        return np.clip(mean, -1.0, 1.0), np.maximum(std, self.std_floor)

    def tail_mass(self, state: MetaDriveState, action: Any) -> float:
        """``exp(-d^2/2)``: the expert's probability of an action no more likely than ``action``."""
        m, s = self._gaussian(state)
        z = (np.asarray(action, dtype=np.float64) - m) / s
        return math.exp(-0.5 * float(z @ z))

    def unlikely(self, state: MetaDriveState, action: Any) -> bool:
        return self.tail_mass(state, action) < 1.0 - self.confidence

    # -- 2. imminent crash / out of road --------------------------------------------------------------
    def unsafe(self, state: MetaDriveState, action: Any) -> bool:
        """The look-ahead under ``action`` predicts an accident that the expert's action does not."""
        return self.predicts_accident(state, action) and not self._expert_accident(state)

    def _expert_accident(self, state: MetaDriveState) -> bool:
        if self._last is None or self._last[0] is not state:
            self._last = (state, self.predicts_accident(state, self.expert(state)))
        return self._last[1]

    @staticmethod
    def predicts_accident(s: MetaDriveState, action: Any) -> bool:
        """Holding ``action`` for LOOKAHEAD_S: the ego's side crosses the route's edge or its box (+MARGIN)
        touches another object's predicted box (:mod:`~pvp_hitl.tasks.metadrive.planner`)."""
        poses = rollout(s, action, round(LOOKAHEAD_S / DT))
        return bool(off_road(s, poses).any() or contacts(s, poses, MARGIN).any())

    # -- the error model ----------------------------------------------------------------------------
    def violating_action(self, state: MetaDriveState, rng: np.random.Generator) -> np.ndarray | None:
        """An action with ``C = 1``: a sloppy input beyond the 95 % ellipse (see the module doc)."""
        m, s = self._gaussian(state)
        for _ in range(64):
            if math.isinf(self.error_span):
                a = rng.uniform(-1.0, 1.0, 2)
            else:
                r = rng.uniform(self.radius, self.error_span * self.radius) * 1.0001
                phi = rng.uniform(0.0, 2.0 * math.pi)
                a = np.clip(m + r * s * np.array([math.cos(phi), math.sin(phi)]), -1.0, 1.0)
            a = a.astype(np.float32)
            if self(state, a):
                return a
        corners = np.array([[-1, -1], [-1, 1], [1, -1], [1, 1]], dtype=np.float32)  # the farthest corner
        a = corners[np.argmax((((corners - m) / s) ** 2).sum(axis=1))]
        return a if self(state, a) else None
