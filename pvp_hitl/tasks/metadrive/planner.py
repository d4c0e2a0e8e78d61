"""The look-ahead model of the MetaDrive task and the teacher built on it (see :mod:`pvp_hitl.tasks.metadrive`).

Everything here reads a :class:`~pvp_hitl.tasks.metadrive.expert.MetaDriveState` only (no simulator).

Model: the ego follows a kinematic bicycle fitted to MetaDrive 0.4.3's default vehicle (:data:`YAW_GAIN`,
:data:`ACCEL_GAIN`, :data:`BRAKE_GAIN`) while holding one action; every other object (traffic, broken-down
cars, cones, warning triangles; ``MetaDriveState.others``) keeps its velocity and heading. A *contact* is an
overlap of the ego's box (grown by a margin) with another object's box at some look-ahead step (separating
axis test on the four box axes); *off road* is the ego's side crossing the lateral range of its route.

Teacher (:class:`GuardedTeacher`): MetaDrive's own rule-based ``IDMPolicy`` (lane keeping by PID, IDM car
following, lane changes around slow or stopped cars; its action arrives in ``MetaDriveState.prior_action``,
computed by the simulator) with a guard: if holding the IDM action for :data:`GUARD_HORIZON_S` predicts a
contact, the teacher keeps IDM's steering and picks, among the throttles :data:`GUARD_THROTTLES`, the one whose
first contact comes latest (no contact at all is best; ties go to the earlier, gentler entry). IDM alone does
not yield to vehicles cutting into its lane or crossing at intersections; the guard brakes for them. *Pinned* --
nearly stopped (below :data:`PINNED_SPEED`), IDM wanting to drive on and even full throttle on IDM's steering
blocked -- the guard alone would wait in front of a broken-down car until the time limit (the teacher's one
failure on the test scenes before, and the standing steps that flooded a PVP run's buffers late in training:
``bench/README.md``, issue 17, session 6); the teacher then steers around: the smallest offset from IDM's
steering in :data:`ESCAPE_STEERS` (left first) that, at :data:`ESCAPE_THROTTLE`, neither touches an object nor
leaves the road over the look-ahead. It creeps round in short stop-and-go steps (IDM steers back towards its
lane and the guard brakes again). ``bench/diagnostics/metadrive_expert.py`` measures the teacher (and IDM alone,
and the PPO expert) on the 50 test scenes.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

STEER, THROTTLE = 0, 1
# Fitted on MetaDrive 0.4.3's default vehicle (10 Hz, 40 deg max steering): yaw rate = YAW_GAIN * v *
# tan(steer * max_steer) / wheelbase; dv/dt = ACCEL_GAIN * throttle (>= 0) or BRAKE_GAIN * throttle (< 0).
YAW_GAIN, ACCEL_GAIN, BRAKE_GAIN = 0.71, 2.5, 10.0
DT = 0.1  # look-ahead step [s] (one env step)
GUARD_HORIZON_S = 1.5  # the teacher's look-ahead [s]
GUARD_MARGIN = 0.2  # added to the ego's half length / width for the teacher's contact test [m]
GUARD_THROTTLES = (0.0, -0.3, -0.6, -1.0, 1.0)  # the guard's alternatives to IDM's throttle, in order of preference
PINNED_SPEED = 1.0  # below this speed [m/s] a blocked teacher steers around instead of standing still
ESCAPE_STEERS = (0.25, 0.5, 0.75, 1.0, 1.5, 2.0)  # offsets from IDM's steering tried when pinned, each on both sides
ESCAPE_THROTTLE = 0.5  # the throttle of an escape
# The oracle's ellipse around the teacher's action: the authors' simulated-human steering std and the shipped
# PPO expert's typical throttle std (its median over its own test-scene steps; see expert.py).
TEACHER_STD = (0.1365, 0.23)
OTHERS_RANGE = 40.0  # objects farther than this from the ego are left out of the snapshot [m]
# columns of MetaDriveState.others
OX, OY, OHEAD, OVX, OVY, OHL, OHW = range(7)


def rollout(s: Any, action: Any, steps: int) -> np.ndarray:
    """The ego's poses ``(steps, 3)`` (x, y, heading) after each of ``steps`` steps holding ``action``."""
    steer = min(max(float(action[STEER]), -1.0), 1.0) * s.max_steer
    thr = min(max(float(action[THROTTLE]), -1.0), 1.0)
    acc = (ACCEL_GAIN if thr >= 0.0 else BRAKE_GAIN) * thr
    x, y, psi, v = float(s.position[0]), float(s.position[1]), float(s.heading), float(s.speed)
    yaw = YAW_GAIN * math.tan(steer) / s.wheelbase * DT
    poses = np.empty((steps, 3))
    for k in range(steps):
        v = min(max(v + acc * DT, 0.0), s.max_speed)
        psi += yaw * v
        x += v * math.cos(psi) * DT
        y += v * math.sin(psi) * DT
        poses[k] = x, y, psi
    return poses


def off_road(s: Any, poses: np.ndarray) -> np.ndarray:
    """Per pose: the ego's side (centre +- half width) outside the route's lateral range."""
    if not len(s.road_points):
        return np.zeros(len(poses), dtype=bool)
    rel = poses[:, None, :2] - s.road_points[None]  # (K, N, 2)
    j = np.argmin(np.einsum("knd,knd->kn", rel, rel), axis=1)
    lat = np.einsum("kd,kd->k", rel[np.arange(len(poses)), j], s.road_normals[j])
    half = 0.5 * s.size[1]  # MetaDrive's out-of-road fires about when the body's edge crosses the boundary
    return (lat - half < s.road_left[j]) | (lat + half > s.road_right[j])


def contacts(s: Any, poses: np.ndarray, margin: float) -> np.ndarray:
    """Per pose ``k`` (time ``(k + 1) * DT``): the ego's box (+``margin``) overlaps an object's predicted box."""
    o = s.others
    if not len(o):
        return np.zeros(len(poses), dtype=bool)
    t = DT * np.arange(1, len(poses) + 1)[:, None]  # (K, 1)
    dx = o[None, :, OX] + o[None, :, OVX] * t - poses[:, None, 0]  # (K, M)
    dy = o[None, :, OY] + o[None, :, OVY] * t - poses[:, None, 1]
    ce, se = np.cos(poses[:, 2:3]), np.sin(poses[:, 2:3])  # (K, 1)
    co, so = np.cos(o[None, :, OHEAD]), np.sin(o[None, :, OHEAD])  # (1, M)
    el, ew = 0.5 * s.size[0] + margin, 0.5 * s.size[1] + margin
    ol, ow = o[None, :, OHL], o[None, :, OHW]
    cos_rel = np.abs(ce * co + se * so)  # |cos(psi_e - psi_o)|
    sin_rel = np.abs(se * co - ce * so)
    sep = np.abs(dx * ce + dy * se) > el + ol * cos_rel + ow * sin_rel  # the ego's long axis
    sep |= np.abs(-dx * se + dy * ce) > ew + ol * sin_rel + ow * cos_rel  # the ego's lateral axis
    sep |= np.abs(dx * co + dy * so) > ol + el * cos_rel + ew * sin_rel  # the object's long axis
    sep |= np.abs(-dx * so + dy * co) > ow + el * sin_rel + ew * cos_rel  # the object's lateral axis
    return ~sep.all(axis=1)


def first_contact(s: Any, action: Any, steps: int, margin: float = GUARD_MARGIN) -> int:
    """The index of the first look-ahead step with a contact holding ``action``, ``steps`` if none."""
    hit = contacts(s, rollout(s, action, steps), margin)
    return int(np.argmax(hit)) if hit.any() else steps


class GuardedTeacher:
    """MetaDrive's IDM policy (``state.prior_action``) with a braking guard on the look-ahead model.

    Deterministic and stateless given the snapshot (IDM's own state lives in the simulator); cached per state.
    """

    def __init__(self, horizon_s: float = GUARD_HORIZON_S, throttles: tuple[float, ...] = GUARD_THROTTLES,
                 guard: bool = True, std: tuple[float, float] = TEACHER_STD, escape: bool = True) -> None:
        self.std = np.asarray(std, dtype=np.float64)
        self.std.flags.writeable = False
        self.steps = max(1, round(horizon_s / DT))
        self.throttles, self.guard, self.escape = tuple(float(t) for t in throttles), bool(guard), bool(escape)
        self._last: tuple[Any, np.ndarray, bool] | None = None

    def plan(self, state: Any) -> tuple[np.ndarray, bool]:
        """``(action, guarded)``: the teacher's action and whether the guard replaced IDM's throttle."""
        if self._last is not None and self._last[0] is state:
            return self._last[1], self._last[2]
        prior = np.clip(np.asarray(state.prior_action, dtype=np.float64), -1.0, 1.0)
        action, guarded = prior, False
        if self.guard and first_contact(state, prior, self.steps) < self.steps:
            escape = self._escape(state, prior) if self.escape and state.speed < PINNED_SPEED else None
            if escape is not None:
                action = escape
            else:
                best = -1
                for thr in (prior[THROTTLE], *self.throttles):
                    cand = np.array([prior[STEER], thr])
                    k = first_contact(state, cand, self.steps)
                    if k > best:
                        best, action = k, cand
                    if k >= self.steps:
                        break
            guarded = bool(np.any(action != prior))
        out = action.astype(np.float32)
        out.flags.writeable = False
        self._last = (state, out, guarded)
        return out, guarded

    def _escape(self, state: Any, prior: np.ndarray) -> np.ndarray | None:
        """Pinned (nearly stopped, IDM's way blocked): the forward action closest to IDM's steering whose
        look-ahead neither touches an object nor leaves the road; None if there is none (then it waits)."""
        if prior[THROTTLE] <= 0.0:  # IDM itself wants to wait (a red light, a queue): not pinned
            return None
        if first_contact(state, (prior[STEER], 1.0), self.steps) >= self.steps:
            return None  # going straight on is free: the ordinary guard handles it
        for offset in ESCAPE_STEERS:
            for sign in (1.0, -1.0):
                cand = np.array([min(max(prior[STEER] + sign * offset, -1.0), 1.0), ESCAPE_THROTTLE])
                poses = rollout(state, cand, self.steps)
                if not (contacts(state, poses, GUARD_MARGIN).any() or off_road(state, poses).any()):
                    return cand
        return None

    def __call__(self, state: Any) -> np.ndarray:
        return self.plan(state)[0]

    def distribution(self, state: Any) -> tuple[np.ndarray, np.ndarray]:
        """``(action, std)``: the oracle's Gaussian, centred on the teacher's action with the fixed ``std``."""
        return self.plan(state)[0].astype(np.float64), self.std
