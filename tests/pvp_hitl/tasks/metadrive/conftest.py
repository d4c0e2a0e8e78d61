"""Fixtures of the MetaDrive task's tests: a task, the teacher driving it, hand-made snapshots, float bytes, and a
call with metadrive's own code in place of the fast path."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pvp_hitl.tasks import make_task


@pytest.fixture
def task(md):
    """The metadrive task (offline), its simulator in this process."""
    t = make_task("metadrive")
    yield t
    t.close()


def _drive(task, steps: int) -> int:
    """Let the expert drive ``steps`` steps; return how many of its actions the oracle flagged."""
    flagged = 0
    for _ in range(steps):
        state = task.state()
        action = task.expert(state)
        flagged += task.oracle(state, action)
        task.step(action)
    return flagged


@pytest.fixture
def drive():
    """``drive(task, steps)``: the expert drives; returns how many of its actions the oracle flagged."""
    return _drive


def _snapshot(others=(), prior=(0.0, 0.5), speed=8.0):
    from pvp_hitl.tasks.metadrive.expert import MetaDriveState

    return MetaDriveState(
        obs=np.zeros(259, np.float32), expert_obs=np.zeros(275, np.float32), position=np.zeros(2), heading=0.0,
        speed=speed, size=(4.515, 1.852), wheelbase=2.5, max_steer=math.radians(40.0), max_speed=22.0,
        road_points=np.zeros((0, 2)), road_normals=np.zeros((0, 2)), road_left=np.zeros(0), road_right=np.zeros(0),
        others=np.array(others, dtype=np.float64).reshape(-1, 7), prior_action=np.array(prior))


@pytest.fixture
def snapshot():
    """``snapshot(others, prior, speed)``: a hand-made MetaDriveState on an empty road (no simulator)."""
    return _snapshot


def _bytes(value) -> bytes:
    """A value as bytes: arrays by dtype and content, floats as doubles, the rest by repr."""
    if isinstance(value, np.ndarray):
        return value.dtype.str.encode() + repr(value.shape).encode() + value.tobytes()
    if isinstance(value, float):
        return np.float64(value).tobytes()
    if isinstance(value, dict):
        return b"".join(k.encode() + _bytes(v) for k, v in sorted(value.items()))
    if isinstance(value, tuple | list):
        return b"".join(_bytes(v) for v in value)
    return repr(value).encode()


@pytest.fixture
def as_bytes():
    """``as_bytes(value)``: arrays, floats, dicts and sequences as bytes, to compare floats bit for bit."""
    return _bytes


def _with_stock_code(get):
    from pvp_hitl.tasks.metadrive import fast

    fast.enable(False)
    try:
        return get()
    finally:
        fast.enable(True)


@pytest.fixture
def stock_code():
    """``stock_code(get)``: ``get()`` with metadrive's own code in place (the fast path off for the call only)."""
    return _with_stock_code
