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
:class:`~pvp_hitl.tasks.metadrive_expert.MetaDriveOracle`); any other keyword overrides the MetaDrive
config (nested dicts merged key by key), e.g. ``traffic_density=0.1`` or ``crash_object_done=True``.

Action: ``[steering, throttle]`` in [-1, 1]^2 (indices :data:`STEER`, :data:`THROTTLE`; MetaDrive's own
order, as highway's). Observation: MetaDrive's 259-dim state vector (ego state, navigation, 240 lidar
points; in [0, 1]). Internally the lidar also reports the 4 nearest vehicles (``num_others = 4``), which
the PPO expert reads; the task observation leaves them out (the 259 floats are exactly MetaDrive's default
observation). ``info``: ``cost`` (MetaDrive's ``info["cost"]``: 1 on a step with a crash into a vehicle
or an object, or out of the road), ``success`` (``arrive_dest``), ``route_completion`` (MetaDrive's),
``crash``, ``crash_vehicle``, ``crash_object``, ``out_of_road``, ``velocity``.

Expert and oracle: see :mod:`pvp_hitl.tasks.metadrive_expert`. ``state()`` returns a
:class:`MetaDriveState`: the observation, the expert's observation, the ego's pose and the road and lidar
geometry the oracle's look-ahead reads.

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

import multiprocessing as mp
import os
import weakref
from typing import Any

try:
    import metadrive  # noqa: F401
except ImportError as err:  # pragma: no cover - exercised by the missing-extra test
    raise ImportError("task 'metadrive' needs the metadrive extra: pip install 'pvp-hitl[metadrive]'") from err

import gymnasium as gym
import numpy as np

from pvp_hitl.tasks.base import Task
from pvp_hitl.tasks.metadrive_expert import (
    DEFAULT_STD_FLOOR,
    STEER,
    THROTTLE,
    MetaDriveExpert,
    MetaDriveOracle,
    MetaDriveState,
    expert_observation,
)

OFFLINE_ENV = "PVP_HITL_METADRIVE_OFFLINE"
OBS_DIM, EXPERT_OBS_DIM, NUM_OTHERS = 259, 275, 4
_OTHERS = slice(19, 19 + 4 * NUM_OTHERS)  # the 4 nearest vehicles inside the 275-dim observation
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
_ROAD_BEHIND, _ROAD_AHEAD, _ROAD_STEP = 4.0, 40.0, 2.0  # the sampled road geometry [m]
_local_owner: Any = None  # the simulator that runs in this process, if any


def assets_present() -> bool:
    """True iff MetaDrive's rendering assets are installed and current."""
    from metadrive.engine.asset_loader import AssetLoader

    try:
        return os.path.exists(AssetLoader.asset_path) and not AssetLoader.should_update_asset()
    except (OSError, ValueError):
        return False


def enable_offline() -> None:
    """Let MetaDrive engines start without their assets in this process (no download, no version check)."""
    from metadrive.engine.base_engine import BaseEngine

    if getattr(BaseEngine.try_pull_asset, "_pvp_offline", False):
        return

    def _skip() -> None:  # physics-only engines load no asset
        return None

    _skip._pvp_offline = True  # type: ignore[attr-defined]
    BaseEngine.try_pull_asset = staticmethod(_skip)


def offline_requested(offline: bool | None = None) -> bool:
    if offline is not None:
        return bool(offline)
    return os.environ.get(OFFLINE_ENV, "").strip().lower() in ("1", "true", "yes", "on")


def _merge(base: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    out = {k: _merge(v, {}) if isinstance(v, dict) else v for k, v in base.items()}
    for key, val in overrides.items():
        out[key] = _merge(out[key], val) if isinstance(val, dict) and isinstance(out.get(key), dict) else val
    return out


class _Simulator:
    """A SafeMetaDriveEnv in this process: steps it and builds the info and the state snapshot."""

    def __init__(self, config: dict[str, Any], offline: bool, render: bool) -> None:
        if offline:
            enable_offline()
        from metadrive.envs.safe_metadrive_env import SafeMetaDriveEnv

        self.env = SafeMetaDriveEnv(config)
        self.render_enabled = render
        self.obs: np.ndarray | None = None

    def reset(self, seed: int) -> tuple[np.ndarray, dict]:
        try:
            obs, _ = self.env.reset(seed=int(seed))
        except (OSError, ValueError) as err:  # the first reset starts the engine, which fetches the assets
            if assets_present() or getattr(self.env, "engine", None) is not None:
                raise
            raise RuntimeError(f"MetaDrive could not fetch its assets ({err}); on a machine without internet set "
                               f"{OFFLINE_ENV}=1 or pass offline=True (physics only, no rendering)") from err
        self.obs = np.asarray(obs, dtype=np.float32)
        return self._task_obs(), {"cost": 0.0, "success": False, "route_completion": 0.0, "crash": False,
                                  "out_of_road": False}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        obs, reward, terminated, truncated, md = self.env.step(np.asarray(action, dtype=np.float64))
        self.obs = np.asarray(obs, dtype=np.float32)
        info = {"cost": float(md.get("cost", 0.0)), "success": bool(md.get("arrive_dest", False)),
                "route_completion": float(md.get("route_completion", 0.0)), "crash": bool(md.get("crash", False)),
                "crash_vehicle": bool(md.get("crash_vehicle", False)), "crash_object": bool(md.get("crash_object")),
                "out_of_road": bool(md.get("out_of_road", False)), "velocity": float(md.get("velocity", 0.0))}
        terminated, truncated = bool(terminated), bool(truncated)
        return self._task_obs(), float(reward), terminated, truncated and not terminated, info

    def _task_obs(self) -> np.ndarray:
        return np.concatenate([self.obs[: _OTHERS.start], self.obs[_OTHERS.stop :]])

    def state(self) -> MetaDriveState:
        ego = self.env.agent
        pos = np.asarray(ego.position, dtype=np.float64)[:2]
        heading = float(ego.heading_theta)
        lidar = self.obs[_OTHERS.stop :]
        dist_max = float(ego.config["lidar"]["distance"])
        hit = np.flatnonzero(lidar < 1.0)
        offset = float(getattr(self.env.engine.get_sensor("lidar"), "start_phase_offset", 0.0))
        angles = heading + offset + hit * (2.0 * np.pi / len(lidar))
        r = lidar[hit].astype(np.float64) * dist_max
        obstacles = pos + np.stack([r * np.cos(angles), r * np.sin(angles)], axis=1)
        points, normals, left, right = self._road(ego, pos)
        return MetaDriveState(
            obs=self._task_obs(), expert_obs=expert_observation(self.obs), position=pos, heading=heading,
            speed=float(ego.speed), size=(float(ego.LENGTH), float(ego.WIDTH)),
            wheelbase=float(ego.FRONT_WHEELBASE + ego.REAR_WHEELBASE), max_steer=float(np.deg2rad(ego.max_steering)),
            max_speed=float(ego.max_speed_m_s), road_points=points, road_normals=normals, road_left=left,
            road_right=right, obstacles=obstacles.reshape(-1, 2),
        )

    def _road(self, ego: Any, pos: np.ndarray) -> tuple[np.ndarray, ...]:
        """The route's reference line (its leftmost lane) sampled around the ego, with the road's lateral range."""
        nav = ego.navigation
        empty = (np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0), np.zeros(0))
        if nav is None or not nav.current_ref_lanes:
            return empty
        lane = nav.current_ref_lanes[0]
        long0, _ = lane.local_coordinates(pos)
        width = float(lane.width)
        segments = [(lane, -0.5 * width, -0.5 * width + float(nav.get_current_lateral_range(pos, self.env.engine)))]
        if getattr(nav, "next_ref_lanes", None):
            nxt = nav.next_ref_lanes[0]
            segments.append((nxt, -0.5 * float(nxt.width), (len(nav.next_ref_lanes) - 0.5) * float(nxt.width)))
        pts, nrm, lo, hi = [], [], [], []
        s, seg, start = long0 - _ROAD_BEHIND, 0, 0.0
        while s <= long0 + _ROAD_AHEAD:
            ln, left, right = segments[seg]
            local = s - start
            if local > ln.length and seg + 1 < len(segments):
                start += ln.length
                seg += 1
                continue
            c = np.asarray(ln.position(local, 0.0), dtype=np.float64)[:2]
            n = np.asarray(ln.position(local, 1.0), dtype=np.float64)[:2] - c
            pts.append(c)
            nrm.append(n / max(float(np.linalg.norm(n)), 1e-9))
            lo.append(left)
            hi.append(right)
            s += _ROAD_STEP
        return np.array(pts), np.array(nrm), np.array(lo), np.array(hi)

    def render(self) -> np.ndarray | None:
        if not self.render_enabled:
            return None
        frame = self.env.render(mode="topdown", window=False, screen_size=(400, 400), film_size=(2000, 2000))
        return None if frame is None else np.asarray(frame, dtype=np.uint8)

    def close(self) -> None:
        self.env.close()


def _serve(conn: Any, config: dict[str, Any], offline: bool, render: bool) -> None:
    """The loop of a simulator in a child process: ``(method, args)`` in, ``("ok", result)`` or ``("err", e)`` out."""
    sim = _Simulator(config, offline, render)
    try:
        while True:
            method, args = conn.recv()
            if method == "close":
                break
            try:
                conn.send(("ok", getattr(sim, method)(*args)))
            except Exception as exc:  # noqa: BLE001 - handed to the parent
                conn.send(("err", exc))
    except (EOFError, KeyboardInterrupt):
        pass
    finally:
        sim.close()
        try:
            conn.send(("ok", None))
        except (OSError, BrokenPipeError):
            pass


class _RemoteSimulator:
    """The same interface as :class:`_Simulator`, served by a child process."""

    def __init__(self, config: dict[str, Any], offline: bool, render: bool) -> None:
        ctx = mp.get_context("spawn")  # a fork would copy this process's engine and threads
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_serve, args=(child, config, offline, render), daemon=True)
        self.proc.start()
        child.close()
        self._finalizer = weakref.finalize(self, _RemoteSimulator._stop, self.conn, self.proc)

    def _call(self, method: str, *args: Any) -> Any:
        self.conn.send((method, args))
        status, value = self.conn.recv()
        if status == "err":
            raise value
        return value

    def __getattr__(self, method: str) -> Any:
        if method.startswith("_"):
            raise AttributeError(method)
        return lambda *args: self._call(method, *args)

    @staticmethod
    def _stop(conn: Any, proc: Any) -> None:
        try:
            if proc.is_alive():
                conn.send(("close", ()))
                conn.recv()
        except (OSError, EOFError, BrokenPipeError):
            pass
        proc.join(timeout=10)
        if proc.is_alive():
            proc.terminate()
        conn.close()

    def close(self) -> None:
        self._finalizer()


class MetaDrive(Task):
    """SafeMetaDriveEnv, continuous ``[steering, throttle]``, 259-dim state (see the module doc)."""

    id = "metadrive"
    discrete = False
    train_seeds = range(100, 150)
    test_seeds = range(1000, 1050)
    val_seeds = range(1050, 1100)

    def __init__(self, *, render_mode: str | None = None, offline: bool | None = None, process: str = "auto",
                 std_floor: Any = DEFAULT_STD_FLOOR, **config_overrides: Any) -> None:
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
        self.observation_space = gym.spaces.Box(0.0, 1.0, shape=(OBS_DIM,), dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.expert = MetaDriveExpert()
        self.oracle = MetaDriveOracle(self.expert, std_floor=std_floor)
        local = process == "local" or (process == "auto" and _local_owner is None)
        if local and _local_owner is not None:
            raise RuntimeError("metadrive: another task's simulator already runs in this process; close it or "
                               "use process='subprocess'")
        sim_cls = _Simulator if local else _RemoteSimulator
        self._sim = sim_cls(self.config, self.offline, render_mode is not None)
        if local:
            _local_owner = self._sim
        self._finalizer = weakref.finalize(self, _shutdown, self._sim)  # also when never closed
        self.in_process = local
        self._state: MetaDriveState | None = None
        self._rng = np.random.default_rng()

    def _reset(self, seed: int | None) -> tuple[np.ndarray, dict]:
        self._state = None
        return self._sim.reset(self.scene(seed, self._rng))

    @classmethod
    def scene(cls, seed: int | None, rng: np.random.Generator | None = None) -> int:
        """The MetaDrive scene of a reset seed: a training or test seed is its own scene; any other integer
        picks the training scene ``train_seeds[seed % 50]``; None a random training scene."""
        if seed is None:
            seed = int((rng or np.random.default_rng()).integers(len(cls.train_seeds)))
        seed = int(seed)
        if seed in cls.train_seeds or seed in cls.test_seeds:
            return seed
        return int(cls.train_seeds[seed % len(cls.train_seeds)])

    def _step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        self._state = None
        return self._sim.step(np.asarray(action, dtype=np.float32))

    def state(self) -> MetaDriveState:
        if self._state is None:
            self._state = self._sim.state()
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


__all__ = ["OFFLINE_ENV", "STEER", "THROTTLE", "MetaDrive", "MetaDriveState", "assets_present", "enable_offline"]
