"""MetaDrive safety benchmark (``SafeMetaDriveEnv``), with MetaDrive's PPO expert and a likelihood oracle.

Needs the optional extra: ``pip install 'pvp-hitl[metadrive]'`` (``metadrive-simulator==0.4.3``);
without it, asking for the task raises an ImportError that says so.

Environment: ``SafeMetaDriveEnv`` as in the paper's appendix E and the authors' human-in-the-loop
environment: procedurally generated maps with traffic (``traffic_density = 0.06``), obstacles and
broken-down vehicles (``accident_prob = 0.8``, SafeMetaDriveEnv's default); a crash does not end the
episode, leaving the road or the route does (``out_of_route_done``); a time limit of ``horizon = 1500``
steps at 10 Hz. Training scenes: the 50 maps of seeds 100-149 (start seed 100); test scenes: the 50
maps of seeds 1000-1049 (one MetaDrive env holds both: ``start_seed = 100, num_scenarios = 1000``).
``reset(seed=k)`` with ``k`` outside both sets plays the training scene ``100 + k % 50`` (:meth:`MetaDrive.scene`).
Keywords: ``offline`` and ``process`` (below), ``std_floor`` (the oracle's floor on the expert's std,
default ``DEFAULT_STD_FLOOR``, the authors' simulated-human steering std; see
:class:`~pvp_hitl.tasks.metadrive.expert.MetaDriveOracle`), ``fast`` (default True: MetaDrive's same-result
fast path, :mod:`pvp_hitl.tasks.metadrive.fast`; False runs MetaDrive's own code, bit for bit the same steps);
any other keyword overrides the MetaDrive config (nested dicts merged key by key), e.g. ``traffic_density=0.1``
or ``crash_object_done=True``.

Action: ``[steering, throttle]`` in [-1, 1]^2 (indices :data:`STEER`, :data:`THROTTLE`; MetaDrive's own
order, as highway's). Observation: MetaDrive's 259-dim state vector (ego state, navigation, 240 lidar
points; in [0, 1]) without the two entries that repeat the previous action (:data:`LAST_ACTION`, MetaDrive's
"normalized actions at last steps"): 257 floats. ``last_action=True`` keeps them (259 floats, exactly
MetaDrive's default observation, as the paper's novice saw it). Why they are left out by default: a novice
that sees its previous action learns to repeat it (the "copycat" shortcut of imitation, de Haan et al. 2019),
and the teacher's actions are smooth enough for that to fit nearly every step; at the start of an episode the
previous action is 0, so the copy is "stand still", a fixed point no teacher step ever follows (the teacher
takes over at t = 0): with the entries a trained novice stood still at the start of every test scene
(issue 17; ``bench/README.md``, "The task modules' measured numbers"). The current steering (entry 4, the
wheel's angle, which follows the action at a bounded rate) stays. Internally the lidar also reports the 4
nearest vehicles (``num_others = 4``), which the PPO expert reads; the task observation leaves them out.

``info``: ``cost`` (MetaDrive's ``info["cost"]``: 1 on a step with a crash into a vehicle or an object, or
out of the road), ``success`` (``arrive_dest``), ``route_completion`` (MetaDrive's),
``crash``, ``crash_vehicle``, ``crash_object``, ``out_of_road``, ``velocity``.

Expert (the teacher) and oracle: ``teacher="idm-guard"`` (the default) is MetaDrive's own rule-based
``IDMPolicy`` with a look-ahead braking guard (:class:`~pvp_hitl.tasks.metadrive.planner.GuardedTeacher`);
``"idm"`` is IDMPolicy alone; ``"ppo"`` is MetaDrive's shipped PPO expert (``task.prior`` in every case).
The simulator runs IDMPolicy for the ego inside :meth:`state` (so IDM's controllers advance once per step on
which the state is asked for, as the simulated human does on every step; an evaluation asks for none, and
runs no IDM). The oracle
(:class:`~pvp_hitl.tasks.metadrive.expert.MetaDriveOracle`) takes over outside the teacher's 95 % ellipse or
when the look-ahead predicts an accident the teacher's action avoids. ``state()`` returns a
:class:`MetaDriveState`: the observation, the PPO expert's observation, the ego's pose, the road geometry,
the other objects and IDM's action.

One simulator per process: MetaDrive allows one engine in a process. The first task instance alive in a
process runs its simulator in-process; any further one (e.g. the evaluation task of
:class:`pvp_hitl.run.trainer.Trainer`) runs its own in a child process and talks to it through a pipe
(``process="auto"``; force either with ``process="local"`` / ``"subprocess"``). Both behave identically.

Offline machines: MetaDrive downloads its rendering assets from the internet when the first engine starts
(and refuses to start without them). With ``offline=True`` (or the environment variable
``PVP_HITL_METADRIVE_OFFLINE=1``) the task skips that check and download process-wide
(:func:`enable_offline` replaces ``BaseEngine.try_pull_asset``); physics, state observations, the expert
and the oracle need no assets. Rendering -- and so a real human at a screen -- still needs the real
assets (``python -m metadrive.pull_asset``); ``render_mode="rgb_array"`` without them raises. CI uses the
offline mode.
"""

from __future__ import annotations

import dataclasses
import weakref
from typing import Any

try:
    import metadrive  # noqa: F401
except ImportError as err:  # pragma: no cover - exercised by the missing-extra test
    raise ImportError("task 'metadrive' needs the metadrive extra: pip install 'pvp-hitl[metadrive]'") from err

import gymnasium as gym
import numpy as np

from pvp_hitl.tasks.base import Task
from pvp_hitl.tasks.metadrive.expert import (
    DEFAULT_STD_FLOOR,
    MetaDriveExpert,
    MetaDriveOracle,
    MetaDriveState,
)
from pvp_hitl.tasks.metadrive.planner import STEER, THROTTLE, GuardedTeacher
from pvp_hitl.tasks.metadrive.sim import (
    NUM_OTHERS,
    OFFLINE_ENV,
    RemoteSimulator,
    Simulator,
    assets_present,
    enable_offline,
    offline_requested,
)

OBS_DIM, EXPERT_OBS_DIM = 259, 275  # MetaDrive's default observation; the PPO expert's input
LAST_ACTION = (5, 6)  # the entries of MetaDrive's observation that hold the previous [steering, throttle], in [0, 1]
_KEEP = np.setdiff1d(np.arange(OBS_DIM), LAST_ACTION)
DEFAULT_CONFIG: dict[str, Any] = {
    "start_seed": 100,
    "num_scenarios": 1000,  # seeds 100..1099: the training scenes 100-149 and the test scenes 1000-1049
    "traffic_density": 0.06,
    "accident_prob": 0.8,
    "out_of_route_done": True,
    "horizon": 1500,
    "use_render": False,
    "log_level": 50,
    "vehicle_config": {"lidar": {"num_lasers": 240, "distance": 50, "num_others": NUM_OTHERS}},
}
TEACHERS = ("idm-guard", "idm", "ppo")
_local_owner: Any = None  # the simulator that runs in this process, if any


def _merge(base: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    out = {k: _merge(v, {}) if isinstance(v, dict) else v for k, v in base.items()}
    for key, val in overrides.items():
        out[key] = _merge(out[key], val) if isinstance(val, dict) and isinstance(out.get(key), dict) else val
    return out


class MetaDrive(Task):
    """SafeMetaDriveEnv, continuous ``[steering, throttle]``, 257-dim state (259 with ``last_action``; module doc)."""

    id = "metadrive"
    discrete = False
    throttle_axis = THROTTLE  # [steering, throttle]: a no-brake human keeps throttle >= 0
    train_seeds = range(100, 150)
    test_seeds = range(1000, 1050)
    val_seeds = range(1050, 1100)

    @classmethod
    def check_options(cls, options: dict[str, Any]) -> int | None:
        """Any key (MetaDrive checks its own config keys when it starts); the time limit is ``horizon``."""
        horizon = options.get("horizon", DEFAULT_CONFIG["horizon"])
        if isinstance(horizon, bool) or not isinstance(horizon, int) or horizon < 1:
            raise ValueError(f"task 'metadrive': task_options.horizon must be a positive integer, got {horizon!r}")
        return horizon

    def __init__(self, *, render_mode: str | None = None, offline: bool | None = None, process: str = "auto",
                 std_floor: Any = DEFAULT_STD_FLOOR, teacher: str = "idm-guard", last_action: bool = False,
                 fast: bool = True, **config_overrides: Any) -> None:
        global _local_owner
        self._finalizer = weakref.finalize(self, lambda: None)
        super().__init__(render_mode)
        if process not in ("auto", "local", "subprocess"):
            raise ValueError(f"metadrive: process must be 'auto', 'local' or 'subprocess', got {process!r}")
        self.offline = offline_requested(offline)
        if render_mode is not None and not assets_present():
            raise ValueError("metadrive: rendering needs MetaDrive's assets; fetch them once with "
                             "`python -m metadrive.pull_asset` (the offline mode runs physics only)")
        self.config = _merge(DEFAULT_CONFIG, config_overrides)
        if self.config["vehicle_config"]["lidar"].get("num_others") != NUM_OTHERS:
            raise ValueError("metadrive: the expert needs vehicle_config.lidar.num_others = 4")
        self.max_episode_steps = int(self.config["horizon"])
        if not isinstance(last_action, bool):
            raise ValueError(f"metadrive: last_action must be True or False, got {last_action!r}")
        self.last_action = last_action
        dim = OBS_DIM if last_action else len(_KEEP)
        self.observation_space = gym.spaces.Box(0.0, 1.0, shape=(dim,), dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        if teacher not in TEACHERS:
            raise ValueError(f"metadrive: teacher must be one of {TEACHERS}, got {teacher!r}")
        self.prior = MetaDriveExpert()
        self.expert = self.prior if teacher == "ppo" else GuardedTeacher(guard=teacher == "idm-guard")
        self.teacher = teacher
        self.oracle = MetaDriveOracle(self.expert, std_floor=std_floor)
        local = process == "local" or (process == "auto" and _local_owner is None)
        if local and _local_owner is not None:
            raise RuntimeError("metadrive: another task's simulator already runs in this process; close it or "
                               "use process='subprocess'")
        if not isinstance(fast, bool):
            raise ValueError(f"metadrive: fast must be True or False, got {fast!r}")
        sim_cls = Simulator if local else RemoteSimulator
        self._sim = sim_cls(self.config, self.offline, render_mode is not None, fast)
        if local:
            _local_owner = self._sim
        self._finalizer = weakref.finalize(self, _shutdown, self._sim)  # also when never closed
        self.in_process = local
        self._state: MetaDriveState | None = None
        self._rng = np.random.default_rng()

    def _reset(self, seed: int | None) -> tuple[np.ndarray, dict]:
        self._state = None
        obs, info = self._sim.reset(self.scene(seed, self._rng))
        return self._novice_obs(obs), info

    @classmethod
    def scene(cls, seed: int | None, rng: np.random.Generator | None = None) -> int:
        """The MetaDrive scene of a reset seed: a training, validation or test seed is its own scene; any other integer
        picks the training scene ``train_seeds[seed % 50]``; None a random training scene."""
        if seed is None:
            seed = int((rng or np.random.default_rng()).integers(len(cls.train_seeds)))
        seed = int(seed)
        if seed in cls.train_seeds or seed in cls.val_seeds or seed in cls.test_seeds:
            return seed
        return int(cls.train_seeds[seed % len(cls.train_seeds)])

    def _step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        self._state = None
        obs, *rest = self._sim.step(np.asarray(action, dtype=np.float32))
        return (self._novice_obs(obs), *rest)

    def _novice_obs(self, obs: np.ndarray) -> np.ndarray:
        """The task observation: MetaDrive's, without the previous action unless ``last_action``."""
        return obs if self.last_action else obs[_KEEP]

    def state(self) -> MetaDriveState:
        if self._state is None:
            state = self._sim.state()
            self._state = state if self.last_action else dataclasses.replace(state, obs=state.obs[_KEEP])
        return self._state

    def render(self) -> np.ndarray | None:
        return self._sim.render() if self.render_mode == "rgb_array" else None

    def close(self) -> None:
        self._finalizer()


def _shutdown(sim: Any) -> None:
    global _local_owner
    sim.close()
    if _local_owner is sim:
        _local_owner = None


__all__ = ["LAST_ACTION", "OFFLINE_ENV", "STEER", "THROTTLE", "MetaDrive", "MetaDriveState", "assets_present",
           "enable_offline"]
