"""The straight highway's road searches (pvp_hitl/tasks/highway/road.py): the stock leaders, followers and close
vehicles, ties and order included, and the same traffic with and without them."""

from __future__ import annotations

import numpy as np
import pytest
from highway_env.road.road import Road, RoadNetwork
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.kinematics import Vehicle

from pvp_hitl.tasks.highway import Highway
from pvp_hitl.tasks.highway.road import IndexedRoad, StraightRoad

SEED = Highway.test_seeds[0]


def _road_with_ties(cls: type[StraightRoad] = IndexedRoad) -> StraightRoad:
    road = cls(network=RoadNetwork.straight_road_network(3, speed_limit=30), np_random=np.random.RandomState(0))
    rows = [(50.0, 0.0), (50.0, 0.0), (50.0, 4.0), (80.0, 0.0), (80.0, 0.3), (20.0, 0.0), (20.0, -0.5),
            (65.0, 2.0), (50.0, 8.0), (-6.0, 4.0), (-5.0, 4.0), (120.0, 10.9), (120.0, 11.1), (50.0, 0.0)]
    for x, y in rows:
        road.vehicles.append(IDMVehicle(road, [x, y], speed=20.0))
    road.vehicles.insert(3, Vehicle(road, [50.0, 4.0], speed=25.0))
    return road


@pytest.mark.parametrize("cls", [StraightRoad, IndexedRoad])
def test_neighbour_search_keeps_the_stock_loops_ties(cls):
    road = _road_with_ties(cls)
    if cls is IndexedRoad:
        road.index_lanes()  # the per-lane sorted search (else the inlined loop of StraightRoad)
    outsider = IDMVehicle(road, [50.0, 4.0], speed=10.0)
    for vehicle in [*road.vehicles, outsider]:
        for lane_index in road.network.all_side_lanes(("0", "1", 0)):
            assert road.neighbour_vehicles(vehicle, lane_index) == Road.neighbour_vehicles(road, vehicle, lane_index)


@pytest.mark.parametrize(("see_behind", "sort", "count"), [(False, True, 4), (True, True, None), (True, False, 3)])
def test_close_vehicles_are_the_stock_list_in_the_stock_order(see_behind, sort, count):
    road = _road_with_ties()
    ego = road.vehicles[3]
    edge = [(250.0, 4.0), (249.99999999999997, 4.0), (50.0 - 200.0, 4.0), (191.4213562373095, 145.4213562373095)]
    for x, y in edge:  # 200 m from the ego, or just under
        road.vehicles.append(IDMVehicle(road, [x, y], speed=20.0))
    for distance in (200.0, 30.0, 0.5):
        got = road.close_objects_to(ego, distance, count, see_behind, sort, vehicles_only=True)
        assert got == Road.close_objects_to(road, ego, distance, count, see_behind, sort, vehicles_only=True)


def test_the_inlined_neighbour_search_changes_nothing():
    traces = []
    for fast in (False, True):
        task = Highway(fast_road=fast, prune_behind=None, vehicles_count=15)
        task.reset(seed=SEED + 3)
        rows = []
        for _ in range(60):
            task.step(task.expert(task.state()))
            rows.append(np.array([v.position for v in task.env.road.vehicles]).ravel())
        traces.append(np.concatenate(rows))
    np.testing.assert_array_equal(traces[0], traces[1])
