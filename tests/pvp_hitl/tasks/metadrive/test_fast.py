"""MetaDrive's same-result fast path (pvp_hitl/tasks/metadrive/fast.py, the switch) against the stock code.

Side by side: the fast simulator in this process, the stock one in a child process (MetaDrive allows one engine
per process), both driven by their own teacher; every observation, reward, flag, info and state snapshot is
compared as float bytes at every step, over scenes with traffic, broken-down vehicles and crashes. Offline mode."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest


def _state_bytes(state, as_bytes) -> dict[str, bytes]:
    return {f.name: as_bytes(getattr(state, f.name)) for f in dataclasses.fields(state)}


def _drive_side_by_side(fast, stock, seed: int, steps: int, mode: str, as_bytes) -> dict[str, int]:
    """Both tasks from scene ``seed`` on, the same actions: the fast task's teacher (``"teacher"``), its steering at
    full throttle (``"reckless"``: into the cars and objects ahead), or it swerving hard for 10 steps in every 30
    (``"swerve"``: off the road). Returns what happened."""
    seen = {"steps": 0, "crash_vehicle": 0, "crash_object": 0, "out_of_road": 0, "episodes": 1}
    assert as_bytes(fast.reset(seed=seed)) == as_bytes(stock.reset(seed=seed))
    for t in range(steps):
        state_f, state_s = fast.state(), stock.state()
        same = _state_bytes(state_f, as_bytes) == _state_bytes(state_s, as_bytes)
        assert same, f"state differs at step {t} of scene {seed}"
        action = np.array(fast.expert(state_f), dtype=np.float32)
        assert fast.oracle(state_f, action) == stock.oracle(state_s, action)
        if mode == "reckless":
            action[1] = 1.0
        elif mode == "swerve" and t % 30 >= 20:
            action = np.array([1.0 if (t // 30) % 2 else -1.0, 1.0], dtype=np.float32)
        out_f, out_s = fast.step(action), stock.step(action)
        assert as_bytes(out_f) == as_bytes(out_s), f"step {t} of scene {seed} differs: {out_f[1:]} vs {out_s[1:]}"
        seen["steps"] += 1
        for key in ("crash_vehicle", "crash_object", "out_of_road"):
            seen[key] += bool(out_f[4][key])
        if out_f[2] or out_f[3]:
            seed += 1
            seen["episodes"] += 1
            assert as_bytes(fast.reset(seed=seed)) == as_bytes(stock.reset(seed=seed))
    return seen


def test_the_fast_path_steps_bit_identically_to_metadrive_with_traffic_and_accidents(md, as_bytes):
    from pvp_hitl.tasks import make_task
    from pvp_hitl.tasks.metadrive.fast import active

    fast = make_task("metadrive", fast=True, process="local")
    stock = make_task("metadrive", fast=False, process="subprocess")
    try:
        assert active() and fast._sim.fast
        seen = {}
        for seed, steps, mode in ((100, 120, "reckless"), (1057, 150, "reckless"), (1003, 100, "swerve")):
            for key, n in _drive_side_by_side(fast, stock, seed, steps, mode, as_bytes).items():
                seen[key] = seen.get(key, 0) + n
        assert seen["steps"] == 370 and seen["episodes"] >= 5 and seen["out_of_road"] >= 2
        assert seen["crash_vehicle"] >= 5 and seen["crash_object"] >= 5
    finally:
        fast.close()
        stock.close()
    assert not active()  # closing the simulator restores metadrive's own code


def test_enable_patches_and_restores_metadrive_and_falls_back_where_the_numerics_differ(md, monkeypatch):
    from metadrive.component.lane.straight_lane import StraightLane
    from metadrive.component.sensors.lidar import Lidar

    from pvp_hitl.tasks.metadrive import fast as metadrive_fast

    stock = (StraightLane.__dict__["local_coordinates"], Lidar.__dict__["get_surrounding_objects"])
    assert "is_previous_lane_of" not in StraightLane.__dict__  # inherited from AbstractLane
    try:
        assert metadrive_fast.enable(True) and metadrive_fast.active()
        assert StraightLane.local_coordinates is not stock[0] and "is_previous_lane_of" in StraightLane.__dict__
        assert not metadrive_fast.enable(False) and not metadrive_fast.active()
        assert (StraightLane.__dict__["local_coordinates"], Lidar.__dict__["get_surrounding_objects"]) == stock
        assert "is_previous_lane_of" not in StraightLane.__dict__
        monkeypatch.setattr(metadrive_fast, "applies", lambda: False)  # e.g. numpy's % differs from Python's here
        assert not metadrive_fast.enable(True) and not metadrive_fast.active()
        assert StraightLane.__dict__["local_coordinates"] is stock[0]
    finally:
        metadrive_fast.enable(False)


def test_the_fast_option_must_be_a_bool(md):
    from pvp_hitl.tasks import make_task

    with pytest.raises(ValueError, match="fast must be True or False"):
        make_task("metadrive", fast="yes")
