"""The fast path's Bullet queries (pvp_hitl/tasks/metadrive/fast_queries.py): on a live scene (offline mode), each
returns what metadrive's own function returns on the same state, with the fast path on and off in turn."""

from __future__ import annotations

import numpy as np


def test_the_broad_phase_localisation_and_lidar_queries_return_the_stock_results(task, drive, as_bytes, stock_code):
    from metadrive.component.navigation_module import node_network_navigation as navigation

    from pvp_hitl.tasks.metadrive import fast, fast_queries

    task.reset(seed=task.test_seeds[6])
    drive(task, 40)
    engine = task._sim.env.engine
    lidar, ego = engine.get_sensor("lidar"), task._sim.env.agent
    vehicles = [v for v in engine.get_objects().values() if hasattr(v, "heading")]
    assert fast.active() and len(vehicles) > 3
    found = localised = 0
    for v in vehicles:
        ours = fast_queries.get_surrounding_objects(lidar, v, 50)
        assert ours == stock_code(lambda v=v: lidar.get_surrounding_objects(v, 50))
        found += len(ours)
        where = (v.heading, v.position, engine)
        ours = fast_queries.ray_localization(*where, return_on_lane=True)
        theirs = stock_code(lambda where=where: navigation.ray_localization(*where, return_on_lane=True))
        assert ours[1] == theirs[1] and [(lane, index) for lane, index, _ in ours[0]] == [r[:2] for r in theirs[0]]
        assert as_bytes([d for *_, d in ours[0]]) == as_bytes([d for *_, d in theirs[0]])
        localised += len(ours[0])
    assert found > 0 and localised >= len(vehicles)

    def scan():
        points, objects = lidar.perceive(ego, physics_world=engine.physics_world.dynamic_world, num_lasers=240,
                                         distance=50)
        return np.array(points, dtype=np.float64).copy(), set(objects)

    for _ in range(300):  # on to a state with an object within the lidar's range (the mask casts towards them)
        ours = scan()
        if (ours[0] < 1.0).any():
            break
        drive(task, 1)
    theirs = stock_code(scan)
    assert (ours[0] < 1.0).any() and as_bytes(ours[0]) == as_bytes(theirs[0]) and ours[1] == theirs[1]
