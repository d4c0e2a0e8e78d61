"""The simulator behind the MetaDrive task: a ``SafeMetaDriveEnv`` in this process or in a child process.

:class:`Simulator` steps the env and builds the info and the :class:`MetaDriveState` snapshot (including the
action of MetaDrive's ``IDMPolicy`` for the ego, the teacher's prior, made at an episode's first snapshot);
:class:`RemoteSimulator` serves the same interface from a child process through a pipe. With ``fast`` (the
default) a simulator runs MetaDrive's same-result fast path (:mod:`pvp_hitl.tasks.metadrive.fast`) and samples
the snapshot's road on floats; the numbers are those of MetaDrive's own code. See :mod:`pvp_hitl.tasks.metadrive`.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import os
import weakref
from typing import Any

import numpy as np

from pvp_hitl.tasks.metadrive.expert import MetaDriveState, expert_observation
from pvp_hitl.tasks.metadrive.planner import OTHERS_RANGE

OFFLINE_ENV = "PVP_HITL_METADRIVE_OFFLINE"
NUM_OTHERS = 4
_OTHERS = slice(19, 19 + 4 * NUM_OTHERS)  # the 4 nearest vehicles inside the 275-dim observation
_ROAD_BEHIND, _ROAD_AHEAD, _ROAD_STEP = 4.0, 40.0, 2.0  # the sampled road geometry [m]


def _samples(segments: list[tuple[Any, float, float]], long0: float) -> list[tuple[Any, float, float, float]]:
    """The road's sample points: (lane, longitudinal position on it, lateral range), every _ROAD_STEP metres from
    _ROAD_BEHIND behind the ego's longitudinal position ``long0`` to _ROAD_AHEAD ahead, over the ``segments``."""
    out = []
    s, seg, start = long0 - _ROAD_BEHIND, 0, 0.0
    while s <= long0 + _ROAD_AHEAD:
        ln, left, right = segments[seg]
        local = s - start
        if local > ln.length and seg + 1 < len(segments):
            start += ln.length
            seg += 1
            continue
        out.append((ln, local, left, right))
        s += _ROAD_STEP
    return out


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



class Simulator:
    """A SafeMetaDriveEnv in this process: steps it and builds the info and the state snapshot. ``fast``: MetaDrive's
    same-result fast path (:mod:`pvp_hitl.tasks.metadrive.fast`) while this simulator lives, where it applies."""

    def __init__(self, config: dict[str, Any], offline: bool, render: bool, fast: bool = True) -> None:
        if offline:
            enable_offline()
        from metadrive.envs.safe_metadrive_env import SafeMetaDriveEnv

        from pvp_hitl.tasks.metadrive.fast import enable

        self.fast = enable(fast)
        try:
            self.env = SafeMetaDriveEnv(config)
        except BaseException:
            enable(False)
            raise
        self.render_enabled = render
        self.obs: np.ndarray | None = None
        self.idm: Any = None

    def reset(self, seed: int) -> tuple[np.ndarray, dict]:
        try:
            obs, _ = self.env.reset(seed=int(seed))
        except (OSError, ValueError) as err:  # the first reset starts the engine, which fetches the assets
            if assets_present() or getattr(self.env, "engine", None) is not None:
                raise
            raise RuntimeError(f"MetaDrive could not fetch its assets ({err}); on a machine without internet set "
                               f"{OFFLINE_ENV}=1 or pass offline=True (physics only, no rendering)") from err
        if self.fast:
            from pvp_hitl.tasks.metadrive.fast import prepare

            prepare(self.env.engine)
        self.obs = np.asarray(obs, dtype=np.float32)
        self.idm, self.scene = None, int(seed)  # the teacher's prior: made when a state is first asked for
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
        points, normals, left, right = self._road(ego, pos)
        return MetaDriveState(
            obs=self._task_obs(), expert_obs=expert_observation(self.obs), position=pos, heading=heading,
            speed=float(ego.speed), size=(float(ego.LENGTH), float(ego.WIDTH)),
            wheelbase=float(ego.FRONT_WHEELBASE + ego.REAR_WHEELBASE), max_steer=float(np.deg2rad(ego.max_steering)),
            max_speed=float(ego.max_speed_m_s), road_points=points, road_normals=normals, road_left=left,
            road_right=right, others=self._others(ego, pos), prior_action=self._prior(),
        )

    def _prior(self) -> np.ndarray:
        """IDMPolicy's action for the ego now (advances its controllers: call once per step). The policy is made,
        seeded by the scene, at the episode's first state: an evaluation, which asks none, runs no IDM."""
        if self.idm is None:
            from metadrive.policy.idm_policy import IDMPolicy

            self.idm = IDMPolicy(self.env.agent, self.scene)
        return np.clip(np.asarray(self.idm.act(), dtype=np.float64), -1.0, 1.0)

    def _others(self, ego: Any, pos: np.ndarray) -> np.ndarray:
        """Every other object within OTHERS_RANGE: x, y, heading, vx, vy, half length, half width."""
        rows = []
        for obj in self.env.engine.get_objects().values():
            if obj is ego:
                continue
            p = obj.position
            if (p[0] - pos[0]) ** 2 + (p[1] - pos[1]) ** 2 > OTHERS_RANGE**2:
                continue
            v = obj.velocity
            rows.append((p[0], p[1], obj.heading_theta, v[0], v[1], 0.5 * obj.LENGTH, 0.5 * obj.WIDTH))
        return np.array(rows, dtype=np.float64).reshape(-1, 7)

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
        samples = _samples(segments, long0)
        if self.fast:  # the same floats without a numpy call per sample (fast_lanes.numerics_match: the norm)
            rows = []
            for ln, local, left, right in samples:
                p0, p1 = ln.position(local, 0.0), ln.position(local, 1.0)
                cx, cy = float(p0[0]), float(p0[1])
                nx, ny = float(p1[0]) - cx, float(p1[1]) - cy
                norm = max(math.sqrt(nx * nx + ny * ny), 1e-9)
                rows.append((cx, cy, nx / norm, ny / norm, left, right))
            table = np.array(rows, dtype=np.float64).reshape(-1, 6)
            return table[:, :2].copy(), table[:, 2:4].copy(), table[:, 4].copy(), table[:, 5].copy()
        pts, nrm, lo, hi = [], [], [], []
        for ln, local, left, right in samples:
            c = np.asarray(ln.position(local, 0.0), dtype=np.float64)[:2]
            n = np.asarray(ln.position(local, 1.0), dtype=np.float64)[:2] - c
            pts.append(c)
            nrm.append(n / max(float(np.linalg.norm(n)), 1e-9))
            lo.append(left)
            hi.append(right)
        return np.array(pts), np.array(nrm), np.array(lo), np.array(hi)

    def render(self) -> np.ndarray | None:
        if not self.render_enabled:
            return None
        frame = self.env.render(mode="topdown", window=False, screen_size=(400, 400), film_size=(2000, 2000))
        return None if frame is None else np.asarray(frame, dtype=np.uint8)

    def close(self) -> None:
        from pvp_hitl.tasks.metadrive.fast import enable

        try:
            self.env.close()
        finally:
            enable(False)


def _serve(conn: Any, config: dict[str, Any], offline: bool, render: bool, fast: bool) -> None:
    """The loop of a simulator in a child process: ``(method, args)`` in, ``("ok", result)`` or ``("err", e)`` out."""
    sim = Simulator(config, offline, render, fast)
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


class RemoteSimulator:
    """The same interface as :class:`Simulator`, served by a child process."""

    def __init__(self, config: dict[str, Any], offline: bool, render: bool, fast: bool = True) -> None:
        ctx = mp.get_context("spawn")  # a fork would copy this process's engine and threads
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_serve, args=(child, config, offline, render, fast), daemon=True)
        self.proc.start()
        child.close()
        self._finalizer = weakref.finalize(self, RemoteSimulator._stop, self.conn, self.proc)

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


