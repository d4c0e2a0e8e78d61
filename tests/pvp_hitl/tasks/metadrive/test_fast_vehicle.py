"""The fast path's per-vehicle code (pvp_hitl/tasks/metadrive/fast_vehicle.py): on a live scene (offline mode),
IDM's leader search, the navigation entries, the engine and position properties and the throttle command give what
metadrive's own code gives on the same state, with the fast path on and off in turn."""

from __future__ import annotations


def test_the_leader_search_and_the_navigation_entries_return_the_stock_results(task, drive, as_bytes, stock_code):
    from metadrive.engine.engine_utils import get_engine
    from metadrive.policy.idm_policy import FrontBackObjects

    from pvp_hitl.tasks.metadrive import fast, fast_vehicle

    task.reset(seed=task.test_seeds[7])
    drive(task, 40)
    engine, ego = task._sim.env.engine, task._sim.env.agent
    vehicles = [v for v in engine.get_objects().values() if hasattr(v, "heading")]
    assert fast.active() and len(vehicles) > 3
    leaders = 0
    for v in vehicles:
        assert v.engine is get_engine()
        assert as_bytes(tuple(v.position)) == as_bytes(tuple(stock_code(lambda v=v: v.position)))
        nav = getattr(v, "navigation", None)
        if nav is None or not nav.current_ref_lanes:
            continue
        lanes = nav.current_ref_lanes
        for lane in lanes:
            args = (vehicles, lane, v.position, 100.0, lanes)
            ours = fast_vehicle.get_find_front_back_objs(FrontBackObjects, *args)
            theirs = stock_code(lambda args=args: FrontBackObjects.get_find_front_back_objs(*args))
            assert (ours.front_objs, ours.back_objs) == (theirs.front_objs, theirs.back_objs)
            assert as_bytes([ours.front_dist, ours.back_dist]) == as_bytes([theirs.front_dist, theirs.back_dist])
            leaders += sum(o is not None for o in ours.front_objs)
    assert leaders > 0
    nav = ego.navigation
    for lanes_id, ref_lane in enumerate((nav.current_ref_lanes[0], nav.next_ref_lanes[0])):
        ours = fast_vehicle.get_info_for_checkpoint(nav, lanes_id, ref_lane, ego)
        theirs = stock_code(lambda lanes_id=lanes_id, ref_lane=ref_lane: nav._get_info_for_checkpoint(
            lanes_id, ref_lane, ego))
        assert as_bytes([ours[0], float(ours[1]), tuple(ours[2])]) == as_bytes([theirs[0], float(theirs[1]),
                                                                                tuple(theirs[2])])


def test_the_throttle_command_sets_the_stock_wheel_forces(task, drive, stock_code):
    from pvp_hitl.tasks.metadrive import fast_vehicle

    task.reset(seed=task.test_seeds[7])
    drive(task, 20)
    ego = task._sim.env.agent

    def forces():
        return [(ego.system.getWheel(i).getEngineForce(), ego.system.getWheel(i).getBrake()) for i in range(4)]

    for command in (0.7, 0.0, -0.4, -1.0):
        fast_vehicle.apply_throttle_brake(ego, command)
        ours = forces()
        stock_code(lambda command=command: ego._apply_throttle_brake(command))
        assert ours == forces(), command
