"""MetaDrive's lane geometry on Python floats (pvp_hitl/tasks/metadrive/fast_lanes.py) against the stock lanes:
positions, local coordinates and lane succession, bit for bit, on every lane of several maps. Offline mode."""

from __future__ import annotations

import numpy as np


def test_lane_geometry_equals_metadrive_on_every_lane_of_several_maps(md, as_bytes):
    from metadrive.component.lane.circular_lane import CircularLane
    from metadrive.component.lane.straight_lane import StraightLane

    from pvp_hitl.tasks import make_task
    from pvp_hitl.tasks.metadrive import fast_lanes as lanes

    task = make_task("metadrive", fast=False, process="local")
    rng = np.random.default_rng(0)
    counts = {StraightLane: 0, CircularLane: 0}
    try:
        for seed in (100, 1010, 1077):
            task.reset(seed=seed)
            network = task._sim.env.engine.current_map.road_network
            assert lanes.prepare(network) > 50  # the constants the fast functions read (stock without them)
            all_lanes = [lane for tos in network.graph.values() for ls in tos.values() for lane in ls]
            for lane in all_lanes:
                kind = type(lane)
                if kind not in counts:
                    continue
                counts[kind] += 1
                fast_lc, fast_pos = ((lanes.straight_local_coordinates, lanes.straight_position) if kind is StraightLane
                                     else (lanes.circular_local_coordinates, lanes.circular_position))
                for s, r in zip(rng.uniform(-20, lane.length + 20, 8), rng.normal(0, 6, 8), strict=True):
                    point = lane.position(float(s), float(r))
                    assert as_bytes(tuple(fast_pos(lane, float(s), float(r)))) == as_bytes(tuple(point))
                    for where in (point, tuple(float(c) for c in point), np.asarray(point, dtype=np.float32)):
                        assert as_bytes(fast_lc(lane, where)) == as_bytes(tuple(float(c) for c in
                                                                           lane.local_coordinates(where)))
                for other in all_lanes[:40]:
                    assert lanes.is_previous_lane_of(lane, other) == lane.is_previous_lane_of(other)
    finally:
        task.close()
    assert counts[StraightLane] > 100 and counts[CircularLane] > 50
