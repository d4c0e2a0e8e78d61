"""The straight highway's road searches, inlined with the stock results (issues 16 and 29).

highway-env's ``Road.neighbour_vehicles`` and ``close_objects_to`` loop over every vehicle calling
``local_coordinates`` / ``on_lane`` / ``np.linalg.norm`` (the largest share of a step with 30 vehicles:
``bench/README.md``, "The task modules' measured numbers"). On a road of straight lanes along +x these are a
subtraction each: ``np.dot`` of two 2-vectors, as numpy computes it, is ``0.0 + a0 * b0 + a1 * b1``
(:func:`~pvp_hitl.tasks.highway.fast_road.numerics_match` checks it), and with the direction ``(1, 0)`` the
products are exact. :class:`StraightRoad` inlines the neighbour loop; :class:`IndexedRoad` also sorts, once per
``act`` phase (nothing moves before ``step``), the vehicles on each lane by longitudinal position, so that a
leader and a follower are a bisection away, and returns ``close_objects_to``'s list computing a norm only where
the x and y offsets do not decide it. Both keep the stock loops' ties (the last of equal leaders, the first of
equal followers, a stable sort) and fall back to the stock code off the straight road (road objects,
connected-lane search, other lanes).
"""

from __future__ import annotations

import bisect

import numpy as np
from highway_env.road.lane import StraightLane
from highway_env.road.road import Road

MARGIN = 1e-6  # [m] slack of a skip test over the stock threshold it stands for, >> the rounding of a norm


class LaneConstants:
    """A straight lane's constants as Python floats (the stock code's values)."""

    __slots__ = ("sx", "sy", "d0", "d1", "l0", "l1", "length", "heading", "half", "lo", "hi")

    def __init__(self, lane: StraightLane) -> None:
        self.sx, self.sy = (float(c) for c in lane.start)
        self.d0, self.d1 = (float(c) for c in lane.direction)
        self.l0, self.l1 = (float(c) for c in lane.direction_lateral)
        self.length, self.heading = float(lane.length), float(lane.heading)
        self.half = lane.width / 2 + 1  # on_lane's margin=1 in the stock neighbour search
        self.lo, self.hi = -lane.VEHICLE_LENGTH, lane.length + lane.VEHICLE_LENGTH

    def long(self, x: float, y: float) -> float:
        """``local_coordinates(position)[0]``."""
        return 0.0 + (x - self.sx) * self.d0 + (y - self.sy) * self.d1

    def lat(self, x: float, y: float) -> float:
        """``local_coordinates(position)[1]``."""
        return 0.0 + (x - self.sx) * self.l0 + (y - self.sy) * self.l1


def straight_lanes(road: Road) -> tuple[tuple[str, str], list, list[LaneConstants]] | None:
    """The road's one edge (nodes), its lanes and their constants; None unless the network is one road,
    leading nowhere, of straight lanes along +x."""
    graph = road.network.graph
    edges = [(f, t) for f, tos in graph.items() for t in tos]
    if len(edges) != 1 or edges[0][1] in graph:
        return None
    lanes = graph[edges[0][0]][edges[0][1]]
    if not lanes or any(type(lane) is not StraightLane or lane.direction.tolist() != [1.0, 0.0] for lane in lanes):
        return None
    return edges[0], lanes, [LaneConstants(lane) for lane in lanes]


class StraightRoad(Road):
    """A :class:`Road` whose ``neighbour_vehicles`` is inlined for lanes along +x (the straight
    highway): the same leader and follower as highway-env's loop (ties included) without its
    per-vehicle ``local_coordinates`` / ``on_lane`` calls (see the module doc). The others'
    positions are read once per ``act`` phase (nothing moves between ``act`` and ``step``)."""

    def act(self) -> None:
        self._xy = None
        super().act()
        self._xy = None

    def neighbour_vehicles(self, vehicle, lane_index=None):
        lane_index = lane_index or vehicle.lane_index
        if not lane_index:
            return None, None
        lane = self.network.get_lane(lane_index)
        if (self.objects or self.neighbour_vehicles_connected_lanes or type(lane) is not StraightLane
                or lane.direction[0] != 1.0 or lane.direction[1] != 0.0):
            return super().neighbour_vehicles(vehicle, lane_index)
        xy = getattr(self, "_xy", None)
        if xy is None or len(xy) != len(self.vehicles):
            xy = [(float(v.position[0]), float(v.position[1]), v) for v in self.vehicles]
            if getattr(self, "_xy", 0) is None:  # inside act(): keep for the other vehicles' calls
                self._xy = xy
        sx, sy = float(lane.start[0]), float(lane.start[1])
        s = float(vehicle.position[0]) - sx
        half, lo, hi = lane.width / 2 + 1, -lane.VEHICLE_LENGTH, lane.length + lane.VEHICLE_LENGTH
        s_front = s_rear = None
        v_front = v_rear = None
        for x, y, v in xy:  # highway-env's loop, with the straight lane's local coordinates inlined
            if v is vehicle or abs(y - sy) > half:
                continue
            s_v = x - sx
            if not lo <= s_v < hi:
                continue
            if s <= s_v and (s_front is None or s_v <= s_front):
                s_front, v_front = s_v, v
            if s_v < s and (s_rear is None or s_v > s_rear):
                s_rear, v_rear = s_v, v
        return v_front, v_rear



class IndexedRoad(StraightRoad):
    """:class:`StraightRoad` with per-lane sorted vehicles during ``act`` and an inlined ``close_objects_to``."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.geometry = straight_lanes(self)
        self._table: dict | None = None
        self._index: dict[int, int] = {}

    def index_lanes(self) -> list[list[float]]:
        """Sort, per lane, the vehicles the stock neighbour search counts as on it (its ``on_lane`` test,
        margin 1) by longitudinal position, for the searches until :meth:`drop_index`. Returns the
        vehicles' positions ``[x, y]``."""
        (f, t), _, lanes = self.geometry
        xy = [v.position.tolist() for v in self.vehicles]
        self._table, self._index = {}, {id(v): j for j, v in enumerate(self.vehicles)}
        for k, lane in enumerate(lanes):
            sx, sy, half, lo, hi = lane.sx, lane.sy, lane.half, lane.lo, lane.hi
            rows = sorted((x - sx, j) for j, (x, y) in enumerate(xy) if not abs(y - sy) > half and lo <= x - sx < hi)
            self._table[(f, t, k)] = ([r[0] for r in rows], [r[1] for r in rows], sx)
        return xy

    def drop_index(self) -> None:
        self._table = None

    def neighbours(self, i: int, x: float, lane_index) -> tuple[int | None, int | None]:
        """Indices of the leader and the follower, on ``lane_index``, of vehicle ``i`` (-1: not on the
        road) at ``x``: the stock loop's nearest ahead (``s <= s_v``, the last of equal ones) and behind
        (the first of equal ones)."""
        svals, idx, sx = self._table[lane_index]
        s, n = x - sx, len(svals)
        k = start = bisect.bisect_left(svals, s)
        front = None
        while k < n and idx[k] == i:
            k += 1
        if k < n:
            front, s_front = idx[k], svals[k]
            k += 1
            while k < n and svals[k] == s_front:
                if idx[k] != i:
                    front = idx[k]
                k += 1
        k, rear = start - 1, None
        if k >= 0:
            while k > 0 and svals[k - 1] == svals[k]:
                k -= 1
            rear = idx[k]
        return front, rear

    def neighbour_vehicles(self, vehicle, lane_index=None):
        lane_index = lane_index or vehicle.lane_index
        if self._table is None or lane_index not in self._table:
            return super().neighbour_vehicles(vehicle, lane_index)
        vs = self.vehicles
        front, rear = self.neighbours(self._index.get(id(vehicle), -1), float(vehicle.position[0]), lane_index)
        return (None if front is None else vs[front]), (None if rear is None else vs[rear])

    def close_objects_to(self, vehicle, distance, count=None, see_behind=True, sort=True, vehicles_only=False):
        """The stock vehicles within ``distance``, ``lane_distance_to`` inlined; same list, same order."""
        lane_index = vehicle.lane_index
        if self.objects or self.geometry is None or not lane_index or lane_index[:2] != self.geometry[0]:
            return super().close_objects_to(vehicle, distance, count, see_behind, sort, vehicles_only)
        lane = self.geometry[2][lane_index[2]]
        ex, ey = vehicle.position.tolist()
        own, behind, close = lane.long(ex, ey), -2 * vehicle.LENGTH, []
        for v in self.vehicles:
            if v is vehicle:
                continue
            x, y = v.position.tolist()
            ax, ay = abs(x - ex), abs(y - ey)
            if ax > distance + MARGIN or ay > distance + MARGIN:
                continue  # the norm is at least max(ax, ay)
            if ax + ay >= distance - MARGIN and not np.linalg.norm(v.position - vehicle.position) < distance:
                continue  # undecided by ax + ay (at least the norm): the stock test
            gap = lane.long(x, y) - own
            if see_behind or behind < gap:
                close.append((abs(gap), v))
        if sort:
            close.sort(key=lambda row: row[0])  # stable, as sorted() on the stock list
        close = [v for _, v in close]
        return close if count is None else close[:count]
