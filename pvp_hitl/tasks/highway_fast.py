"""Same-result fast paths for highway-env's simulation on a straight road (issue 29).

:class:`FastRoad` is a highway-env :class:`Road` whose ``act`` and ``step`` do what the stock
``IDMVehicle.act`` / ``Vehicle.step`` / ``Road.step`` do, with bit-identical floats, at a fraction of
the CPU time: scalar arithmetic in Python floats, written in the stock order of operations (IEEE double
like ``np.float64``; ``min(hi, max(lo, x))`` is ``np.clip``'s rule), straight-lane geometry inlined
(``np.dot`` of two 2-vectors is ``0.0 + a0 * b0 + a1 * b1``), and the transcendental functions (tan,
arctan, arcsin, cos, sin, power) computed by the same numpy functions as the stock code but once per
phase over an array of all vehicles instead of once per vehicle and call. Each vehicle's leader and
follower come from per-lane lists sorted once per ``act`` phase (the ties of the stock loop kept); the
collision loop skips, before the stock check, pairs farther apart than its own spherical pre-check
could ever accept. The lane-change decision (MOBIL, ``change_lane_policy``) runs the stock code.

It applies only where these equalities are known to hold, and runs the stock code otherwise: a
network of one road of straight lanes along +x whose end leads nowhere (``follow_road`` is then a
no-op), no road objects, no recorded history, no connected-lane neighbour search, every vehicle of
exactly highway-env's ``Vehicle`` or ``IDMVehicle`` class, and numpy's functions agreeing, elementwise,
between scalars and arrays on this machine (:func:`numerics_match`, checked once per process: numpy may
use SIMD libraries whose last bit differs from ``math``'s, so ``math.tan`` and the like are never used).
"""

from __future__ import annotations

import bisect
import functools

import numpy as np
from highway_env.road.lane import StraightLane
from highway_env.road.road import Road
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.kinematics import Vehicle

_PI, _TWO_PI = np.pi, 2 * np.pi
_IDM = IDMVehicle
_NEG_KP_LAT, _KP_HEAD, _MAX_STEER = -_IDM.KP_LATERAL, _IDM.KP_HEADING, _IDM.MAX_STEERING_ANGLE
_PI4 = np.pi / 4
_TWO_SQRT_AB = 2 * np.sqrt(-_IDM.COMFORT_ACC_MAX * _IDM.COMFORT_ACC_MIN)
_MARGIN = 1e-6  # [m] the collision pre-skip's slack over the stock test's threshold, >> its rounding


def _scalar_is_elementwise(f, *args: np.ndarray) -> bool:
    whole = f(*args).tolist()
    return all(f(*(float(a[i]) for a in args)) == whole[i] for i in range(len(whole)))


@functools.cache
def numerics_match() -> bool:
    """Whether, here, numpy's functions on scalars equal them on arrays, ``np.dot`` of 2-vectors is
    the ordered sum ``0.0 + a0 * b0 + a1 * b1`` and ``%`` of ``np.float64`` that of ``float``."""
    rng = np.random.default_rng(29)
    x = np.concatenate([rng.uniform(-1.6, 1.6, 200), rng.normal(0.0, 1e-3, 52), [0.0, -0.0, 1.0, -1.0]])
    base, delta = np.abs(x) * 2.0, rng.uniform(3.5, 4.5, len(x))
    ok = all(_scalar_is_elementwise(f, v) for f, v in
             [(np.tan, x), (np.arctan, x), (np.arcsin, np.clip(x, -1.0, 1.0)), (np.cos, x), (np.sin, x)])
    ok = ok and _scalar_is_elementwise(np.power, base, delta) and _scalar_is_elementwise(lambda a: np.power(a, 2), x)
    pairs = rng.normal(0.0, 20.0, (256, 4)).tolist()
    ok = ok and all(float(np.dot(np.array(p[:2]), np.array(p[2:]))) == 0.0 + p[0] * p[2] + p[1] * p[3]
                    for p in pairs)
    return ok and all(float(np.float64(a) % _TWO_PI) == a % _TWO_PI for a in (x * 7.0).tolist())


class _Lane:
    """A straight lane's constants as Python floats (the stock code's values)."""

    __slots__ = ("sx", "sy", "d0", "d1", "l0", "l1", "length", "heading", "half", "lo", "hi", "limit")

    def __init__(self, lane: StraightLane) -> None:
        self.sx, self.sy = (float(c) for c in lane.start)
        self.d0, self.d1 = (float(c) for c in lane.direction)
        self.l0, self.l1 = (float(c) for c in lane.direction_lateral)
        self.length, self.heading = float(lane.length), float(lane.heading)
        self.half = lane.width / 2 + 1  # on_lane's margin=1 of the stock neighbour search
        self.lo, self.hi = -lane.VEHICLE_LENGTH, lane.length + lane.VEHICLE_LENGTH
        self.limit = lane.speed_limit

    def long(self, x: float, y: float) -> float:
        """``local_coordinates(position)[0]``."""
        return 0.0 + (x - self.sx) * self.d0 + (y - self.sy) * self.d1


def _not_zero(x: float) -> float:
    return x if abs(x) > 1e-2 else (1e-2 if x >= 0 else -1e-2)


def _straight_lanes(road: Road) -> tuple[tuple[str, str], list, list[_Lane]] | None:
    """The one road's (nodes, lanes, lane constants), or None where the fast path does not apply."""
    graph = road.network.graph
    edges = [(f, t) for f, tos in graph.items() for t in tos]
    if len(edges) != 1 or edges[0][1] in graph:
        return None
    lanes = graph[edges[0][0]][edges[0][1]]
    if not lanes or any(type(lane) is not StraightLane or lane.direction.tolist() != [1.0, 0.0] for lane in lanes):
        return None
    return edges[0], lanes, [_Lane(lane) for lane in lanes]


class StraightRoad(Road):
    """A :class:`Road` whose ``neighbour_vehicles`` is inlined for lanes along +x (the straight
    highway): the same leader and follower as highway-env's loop (ties included) without its
    per-vehicle ``local_coordinates`` / ``on_lane`` calls (~60 % of a step with 30 vehicles). The others'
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


class FastRoad(StraightRoad):
    """:class:`StraightRoad` with the same-result ``act`` and ``step`` of the module doc."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._geometry = _straight_lanes(self)
        lanes = self._geometry[2] if self._geometry else []
        # lanes along +x from the same x, one heading and length: s and r are x - sx and y - sy exactly
        self._parallel = bool(lanes) and all(
            (lane.d0, lane.d1, abs(lane.l0), lane.l1, lane.sx, lane.heading, lane.length)
            == (1.0, 0.0, 0.0, 1.0, lanes[0].sx, lanes[0].heading, lanes[0].length) for lane in lanes)
        self._table: dict | None = None

    def _fast(self) -> bool:
        return (self._geometry is not None and not self.objects and not self.record_history
                and not self.neighbour_vehicles_connected_lanes
                and all(type(v) is Vehicle or type(v) is _IDM for v in self.vehicles) and numerics_match())

    def close_objects_to(self, vehicle, distance, count=None, see_behind=True, sort=True, vehicles_only=False):
        """The stock vehicles within ``distance`` (``np.linalg.norm`` only where the x and y offsets do not
        decide it), ``lane_distance_to`` inlined for the observer's straight lane; same list, same order."""
        lane_index = vehicle.lane_index
        if self.objects or self._geometry is None or not lane_index or lane_index[:2] != self._geometry[0]:
            return super().close_objects_to(vehicle, distance, count, see_behind, sort, vehicles_only)
        lane = self._geometry[2][lane_index[2]]
        ex, ey = vehicle.position.tolist()
        own = lane.long(ex, ey)
        behind = -2 * vehicle.LENGTH
        close = []
        for v in self.vehicles:
            if v is vehicle:
                continue
            x, y = v.position.tolist()
            ax, ay = abs(x - ex), abs(y - ey)
            if ax > distance + _MARGIN or ay > distance + _MARGIN:
                continue
            if ax + ay >= distance - _MARGIN and not np.linalg.norm(v.position - vehicle.position) < distance:
                continue
            gap = lane.long(x, y) - own
            if see_behind or behind < gap:
                close.append((abs(gap), v))
        if sort:
            close.sort(key=lambda row: row[0])  # stable, as sorted() on the stock list
        close = [v for _, v in close]
        return close if count is None else close[:count]

    # --- act: the others' IDM decisions -------------------------------------------------------------
    def act(self) -> None:
        if not self._fast():
            return super().act()
        xy = self._index_lanes()
        try:
            self._act(self.vehicles, xy, self._geometry[2])
        finally:
            self._table = None

    def _index_lanes(self) -> list[list[float]]:
        """Sort, per lane, the vehicles the stock neighbour search counts as on it (its ``on_lane`` test
        with margin 1), by longitudinal position; valid until a vehicle moves. Returns their positions."""
        (f, t), _, lanes = self._geometry
        vs = self.vehicles
        xy = [v.position.tolist() for v in vs]
        self._table, self._index = {}, {id(v): j for j, v in enumerate(vs)}
        for k, lane in enumerate(lanes):
            sx, sy, half, lo, hi = lane.sx, lane.sy, lane.half, lane.lo, lane.hi
            rows = sorted((x - sx, j) for j, (x, y) in enumerate(xy) if not abs(y - sy) > half and lo <= x - sx < hi)
            self._table[(f, t, k)] = ([r[0] for r in rows], [r[1] for r in rows], sx)
        return xy

    def _neighbours(self, i: int, x: float, lane_index) -> tuple[int | None, int | None]:
        """Indices of the leader and follower of vehicle ``i`` (at ``x``) on ``lane_index``: the stock
        loop's nearest ahead (``s <= s_v``, the last of equal ones) and behind (the first of equal ones)."""
        svals, idx, sx = self._table[lane_index]
        s = x - sx
        n = len(svals)
        k = bisect.bisect_left(svals, s)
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
        k = bisect.bisect_left(svals, s) - 1
        rear = None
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
        i = self._index.get(id(vehicle), -1)
        front, rear = self._neighbours(i, float(vehicle.position[0]), lane_index)
        return (None if front is None else vs[front]), (None if rear is None else vs[rear])

    def _act(self, vs: list, xy: list, lanes: list[_Lane]) -> None:
        """``IDMVehicle.act`` of every non-crashed IDM vehicle (``Vehicle.act()`` of the ego is a no-op)."""
        acting = []
        for j, v in enumerate(vs):  # in the stock order: MOBIL reads the others' target lanes
            if type(v) is _IDM and not v.crashed:
                if v.enable_lane_change:
                    v.change_lane_policy()
                acting.append(j)
        if not acting:
            return
        heading = [v.heading for v in vs]
        cos, sin = np.cos(heading).tolist(), np.sin(heading).tolist()  # each vehicle's direction
        # steering_control: lateral position -> heading -> steering, over the target lane
        nz, q1 = [], []
        for j in acting:
            v, (x, y) = vs[j], xy[j]
            lane = lanes[v.target_lane_index[2]]
            lat = 0.0 + (x - lane.sx) * lane.l0 + (y - lane.sy) * lane.l1
            nz.append(_not_zero(v.speed))
            q1.append(min(1.0, max(-1.0, _NEG_KP_LAT * lat / nz[-1])))
        q2 = []
        for k, command in enumerate(np.arcsin(q1).tolist()):
            v = vs[acting[k]]
            ref = lanes[v.target_lane_index[2]].heading + min(_PI4, max(-_PI4, command))
            rate = _KP_HEAD * (((ref - v.heading) + _PI) % _TWO_PI - _PI)
            q2.append(min(1.0, max(-1.0, v.LENGTH / 2 / nz[k] * rate)))
        steering = np.arctan(2 * np.tan(np.arcsin(q2))).tolist()
        # IDM: one evaluation per lane considered (the current one, and the target one when changing)
        base, delta, ratio, evals = [], [], [], []
        for j in acting:
            v = vs[j]
            lane_indices = (v.lane_index,) if v.lane_index == v.target_lane_index else (
                v.lane_index, v.target_lane_index)
            for lane_index in lane_indices:
                front = self._neighbours(j, xy[j][0], lane_index)[0]
                evals.append(front is not None)
                target = v.target_speed
                if v.lane and v.lane.speed_limit is not None:
                    target = min(v.lane.speed_limit, max(0, target))
                base.append(max(v.speed, 0) / abs(_not_zero(target)))
                delta.append(v.DELTA)
                if front is not None:
                    ratio.append(self._gap(j, front, xy, cos, sin, lanes[v.lane_index[2]]))
        p_free = np.power(base, delta).tolist()
        p_gap = np.power(ratio, 2).tolist() if ratio else []
        e = g = 0
        for k, j in enumerate(acting):
            v = vs[j]
            acc = None
            for _ in range(1 if v.lane_index == v.target_lane_index else 2):
                a = v.COMFORT_ACC_MAX * (1 - p_free[e])
                if evals[e]:
                    a -= v.COMFORT_ACC_MAX * p_gap[g]
                    g += 1
                e += 1
                acc = a if acc is None else min(acc, a)
            steer = min(_MAX_STEER, max(-_MAX_STEER, steering[k]))
            v.action = {"steering": min(_MAX_STEER, max(-_MAX_STEER, steer)),
                        "acceleration": min(v.ACC_MAX, max(-v.ACC_MAX, acc))}

    def _gap(self, j: int, f: int, xy: list, cos: list, sin: list, lane: _Lane) -> float:
        """``desired_gap(ego, front) / not_zero(ego.lane_distance_to(front))``, vehicles ``j`` and ``f``."""
        ego, front = self.vehicles[j], self.vehicles[f]
        se, sf, ce, sne = ego.speed, front.speed, cos[j], sin[j]
        dv = 0.0 + (se * ce - sf * cos[f]) * ce + (se * sne - sf * sin[f]) * sne  # np.dot(v_e - v_f, dir_e)
        d_star = ego.DISTANCE_WANTED + se * ego.TIME_WANTED + se * dv / _TWO_SQRT_AB
        return d_star / _not_zero(lane.long(*xy[f]) - lane.long(*xy[j]))

    # --- step: kinematics, lanes, collisions --------------------------------------------------------
    def step(self, dt: float) -> None:
        if not self._fast():
            return super().step(dt)
        (f, t), lane_objs, lanes = self._geometry
        vs = self.vehicles
        steer = []
        for v in vs:  # Vehicle.clip_actions (and IDMVehicle's timer)
            if type(v) is _IDM:
                v.timer += dt
            action = v.action
            if v.crashed:
                action["steering"] = 0
                action["acceleration"] = -1.0 * v.speed
            action["steering"] = float(action["steering"])
            action["acceleration"] = float(action["acceleration"])
            if v.speed > v.MAX_SPEED:
                action["acceleration"] = min(action["acceleration"], 1.0 * (v.MAX_SPEED - v.speed))
            elif v.speed < v.MIN_SPEED:
                action["acceleration"] = max(action["acceleration"], 1.0 * (v.MIN_SPEED - v.speed))
            steer.append(action["steering"])
        beta = np.arctan(1 / 2 * np.tan(steer))
        course = np.array([v.heading for v in vs]) + beta
        cos, sin, sin_beta = np.cos(course).tolist(), np.sin(course).tolist(), np.sin(beta).tolist()
        parallel = self._parallel
        xy = []
        for j, v in enumerate(vs):  # Vehicle.step
            pos, speed = v.position, v.speed
            x, y = pos.tolist()
            pos[0] = x = x + speed * cos[j] * dt
            pos[1] = y = y + speed * sin[j] * dt
            if v.impact is not None:
                pos += v.impact
                v.crashed = True
                v.impact = None
                x, y = pos.tolist()
            xy.append((x, y))
            v.heading = heading = v.heading + speed * sin_beta[j] / (v.LENGTH / 2) * dt
            v.speed = speed + v.action["acceleration"] * dt
            # on_state_update: get_closest_lane_index(position, heading), the first of the nearest
            angle = abs(((heading - lanes[0].heading) + _PI) % _TWO_PI - _PI)
            if parallel and 0.0 < x - lanes[0].sx < lanes[0].length:  # distance = abs(r) + 0 + 0 + angle
                best_k, best = 0, abs(y - lanes[0].sy) + angle
                for k in range(1, len(lanes)):
                    dist = abs(y - lanes[k].sy) + angle
                    if dist < best:
                        best, best_k = dist, k
            else:
                best_k = self._closest(x, y, heading, lanes, angle if parallel else None)
            v.lane_index = (f, t, best_k)
            v.lane = lane_objs[best_k]
        self._collide(vs, xy, dt)

    @staticmethod
    def _closest(x: float, y: float, heading: float, lanes: list[_Lane], angle: float | None) -> int:
        """``get_closest_lane_index`` of ``(x, y)``, ``heading`` (``angle``: the heading term, if the same
        for every lane): stock ``distance_with_heading`` per lane, the first smallest."""
        best = best_k = None
        for k, lane in enumerate(lanes):
            s = 0.0 + (x - lane.sx) * lane.d0 + (y - lane.sy) * lane.d1
            r = 0.0 + (x - lane.sx) * lane.l0 + (y - lane.sy) * lane.l1
            a = abs(((heading - lane.heading) + _PI) % _TWO_PI - _PI) if angle is None else angle
            dist = abs(r) + max(s - lane.length, 0) + max(0 - s, 0) + 1.0 * a
            if best is None or dist < best:
                best, best_k = dist, k
        return best_k

    @staticmethod
    def _collide(vs: list, xy: list, dt: float) -> None:
        """Road.step's collision loop over the pairs (i < j) in the stock order, skipping those whose
        centres are farther apart along x or y than the stock spherical pre-check's threshold."""
        checking = [j for j, v in enumerate(vs) if v.check_collisions]
        if not checking:
            return
        if len(checking) == 1:  # the ego's: (0, c), ..., (c - 1, c), (c, c + 1), ...
            c = checking[0]
            pairs = [(i, c) for i in range(c)] + [(c, j) for j in range(c + 1, len(vs))]
        else:
            pairs = sorted({(min(c, j), max(c, j)) for c in checking for j in range(len(vs)) if j != c})
        for i, j in pairs:
            a, b = vs[i], vs[j]
            reach = (a.diagonal + b.diagonal) / 2 + a.speed * dt + _MARGIN
            if abs(xy[j][0] - xy[i][0]) > reach or abs(xy[j][1] - xy[i][1]) > reach:
                continue
            a.handle_collisions(b, dt)
