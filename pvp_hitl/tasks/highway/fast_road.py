"""Same-result fast dynamics of highway-env's traffic on the straight highway (issue 29).

:class:`FastRoad` is a highway-env :class:`Road` whose ``act`` and ``step`` do what the stock
``IDMVehicle.act`` / ``Vehicle.step`` / ``Road.step`` do, with bit-identical floats, in a fraction of the
CPU time: the arithmetic in Python floats (IEEE doubles, as ``np.float64``), each expression in the stock
order of operations (floating-point arithmetic is not associative); ``min(hi, max(lo, x))`` for
``np.clip`` (numpy's rule: ``x > lo ? x : lo``, then ``< hi``); the straight lanes' ``local_coordinates``
and neighbour searches inlined (:mod:`pvp_hitl.tasks.highway.road`); and the transcendental functions
(tan, arctan, arcsin, cos, sin, power) computed by the very numpy functions of the stock code, once per
phase on an array of every vehicle instead of once per vehicle and call (``math.atan`` and the like may
differ from numpy in the last bit: numpy uses SIMD libraries). The lane-change decision (MOBIL,
``change_lane_policy``, every 1 s per vehicle) runs the stock code. The collision loop skips, before the
stock test, the pairs farther apart along x or y than that test's own spherical pre-check accepts.

It applies where these equalities hold, and the stock code runs otherwise: a road of straight lanes
along +x leading nowhere (``follow_road`` is then a no-op), no road objects, no recorded history, no
connected-lane search, every vehicle of exactly highway-env's ``Vehicle`` or ``IDMVehicle`` class, and
numpy's functions on scalars equal to them on arrays on this machine (:func:`numerics_match`, checked
once per process).
"""

from __future__ import annotations

import functools

import numpy as np
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.kinematics import Vehicle

from pvp_hitl.tasks.highway.road import MARGIN, IndexedRoad, LaneConstants

_PI, _TWO_PI, _PI4 = np.pi, 2 * np.pi, np.pi / 4
_IDM = IDMVehicle
_NEG_KP_LAT, _KP_HEAD, _MAX_STEER = -_IDM.KP_LATERAL, _IDM.KP_HEADING, _IDM.MAX_STEERING_ANGLE
_TWO_SQRT_AB = 2 * np.sqrt(-_IDM.COMFORT_ACC_MAX * _IDM.COMFORT_ACC_MIN)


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


def _array(xs: list) -> np.ndarray:
    return np.fromiter(xs, np.float64, len(xs))  # the same doubles as np.asarray(xs), in half the time


def _not_zero(x: float) -> float:
    return x if abs(x) > 1e-2 else (1e-2 if x >= 0 else -1e-2)


class FastRoad(IndexedRoad):
    """:class:`IndexedRoad` with the same-result ``act`` and ``step`` of the module doc."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        lanes = self.geometry[2] if self.geometry else []
        # lanes from one x, one heading and length: a lane's distance is abs(y - sy) + angle along the road
        self._parallel = bool(lanes) and all(
            (lane.d0, lane.d1, abs(lane.l0), lane.l1, lane.sx, lane.heading, lane.length)
            == (1.0, 0.0, 0.0, 1.0, lanes[0].sx, lanes[0].heading, lanes[0].length) for lane in lanes)

    def fast(self) -> bool:
        """Whether the fast code applies now (module doc); else the stock code runs."""
        return (self.geometry is not None and not self.objects and not self.record_history
                and not self.neighbour_vehicles_connected_lanes
                and all(type(v) is Vehicle or type(v) is _IDM for v in self.vehicles) and numerics_match())

    def act(self) -> None:
        if not self.fast():
            return super().act()
        xy = self.index_lanes()
        try:
            self._act(self.vehicles, xy, self.geometry[2])
        finally:
            self.drop_index()

    def _act(self, vs: list, xy: list, lanes: list[LaneConstants]) -> None:
        """``IDMVehicle.act`` of every non-crashed IDM vehicle (``Vehicle.act()`` of the ego is a no-op)."""
        acting = []
        for j, v in enumerate(vs):  # in the stock order: MOBIL reads the others' target lanes
            if type(v) is _IDM and not v.crashed:
                if v.enable_lane_change:
                    v.change_lane_policy()
                acting.append((j, v, lanes[v.target_lane_index[2]], _not_zero(v.speed)))
        if not acting:
            return
        headings = _array([v.heading for v in vs])
        cos, sin = np.cos(headings).tolist(), np.sin(headings).tolist()  # each vehicle's direction
        # steering_control: lateral offset -> heading -> steering, towards the target lane's centre
        q1 = [min(1.0, max(-1.0, _NEG_KP_LAT * target.lat(*xy[j]) / nz)) for j, _, target, nz in acting]
        q2 = []
        for (_, v, target, nz), command in zip(acting, np.arcsin(_array(q1)).tolist(), strict=True):
            ref = target.heading + min(_PI4, max(-_PI4, command))
            rate = _KP_HEAD * (((ref - v.heading) + _PI) % _TWO_PI - _PI)
            q2.append(min(1.0, max(-1.0, v.LENGTH / 2 / nz * rate)))
        steering = np.arctan(2 * np.tan(np.arcsin(_array(q2)))).tolist()
        # IDM: one evaluation per lane it considers (its lane; and its target lane while changing)
        base, delta, fronts, gaps = [], [], [], []
        for j, v, _, _ in acting:
            lane, x, speed = lanes[v.lane_index[2]], xy[j][0], v.speed
            target = v.target_speed
            if v.lane and v.lane.speed_limit is not None:
                target = min(v.lane.speed_limit, max(0, target))
            free = max(speed, 0) / abs(_not_zero(target))
            for lane_index in {v.lane_index: None, v.target_lane_index: None}:
                f = self.neighbours(j, x, lane_index)[0]
                base.append(free)
                delta.append(v.DELTA)
                fronts.append(f is not None)
                if f is not None:  # desired_gap(v, front) / not_zero(lane_distance_to(front)), on v's lane
                    ce, se, front = cos[j], sin[j], vs[f]
                    dv = 0.0 + (speed * ce - front.speed * cos[f]) * ce + (speed * se - front.speed * sin[f]) * se
                    d_star = v.DISTANCE_WANTED + speed * v.TIME_WANTED + speed * dv / _TWO_SQRT_AB
                    gaps.append(d_star / _not_zero(lane.long(*xy[f]) - lane.long(*xy[j])))
        free_term = iter(np.power(_array(base), _array(delta)).tolist())
        gap_term = iter(np.power(_array(gaps), 2).tolist())
        evals = iter(fronts)
        for (_, v, _, _), steer in zip(acting, steering, strict=True):
            acc = None
            for _ in range(1 if v.lane_index == v.target_lane_index else 2):
                a = v.COMFORT_ACC_MAX * (1 - next(free_term))
                if next(evals):
                    a -= v.COMFORT_ACC_MAX * next(gap_term)
                acc = a if acc is None else min(acc, a)
            steer = min(_MAX_STEER, max(-_MAX_STEER, steer))  # steering_control's clip, then act's
            v.action = {"steering": min(_MAX_STEER, max(-_MAX_STEER, steer)),
                        "acceleration": min(v.ACC_MAX, max(-v.ACC_MAX, acc))}

    def step(self, dt: float) -> None:
        if not self.fast():
            return super().step(dt)
        (f, t), lane_objs, lanes = self.geometry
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
        beta = np.arctan(1 / 2 * np.tan(_array(steer)))
        course = _array([v.heading for v in vs]) + beta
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
    def _closest(x: float, y: float, heading: float, lanes: list[LaneConstants], angle: float | None) -> int:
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
            reach = (a.diagonal + b.diagonal) / 2 + a.speed * dt + MARGIN
            if abs(xy[j][0] - xy[i][0]) > reach or abs(xy[j][1] - xy[i][1]) > reach:
                continue
            a.handle_collisions(b, dt)
