"""MetaDrive's lane geometry with the stock floats and without numpy scalars (issue 29; see :mod:`.fast`).

metadrive 0.4.3's ``StraightLane`` and ``CircularLane`` keep their constants in numpy arrays and scalars, so
every ``local_coordinates`` / ``position`` / ``is_previous_lane_of`` call indexes arrays and does numpy scalar
arithmetic (with five ``wrap_to_pi`` calls per circular ``local_coordinates``): together the largest single
share of a MetaDrive step's Python. The functions here compute the same expressions, in the same order, on the
same values held as Python floats. IEEE doubles give the same ``+ - * /`` whatever the wrapper type, ``math``
functions are those of the stock code, and the two numpy operations whose Python counterpart is a different
routine -- ``%`` and ``** 2`` of ``np.float64`` -- are checked against Python's once per process
(:func:`numerics_match`). The constants of a lane are cached on it (``_pvp_geometry``) by :func:`prepare`, for
every lane of a map once it is built (each reset; map building reassigns lane attributes --
``update_properties``, ``reset_start_end`` -- and a built map's lanes never change; the cache also holds the
objects it was read from, and ``prepare`` re-reads a lane whose attributes were reassigned since). A lane
without the cache -- one being built, or a kind not covered here -- runs the stock code.
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np
from metadrive.component.lane.circular_lane import CircularLane
from metadrive.component.lane.straight_lane import StraightLane
from metadrive.utils.math import Vector

PI = np.pi
TWO_PI = 2 * np.pi
_SCALARS = (float, int, np.float64, np.float32, np.int64)


@functools.cache
def numerics_match() -> bool:
    """Whether, here, ``%`` (by 2 pi) and ``** 2`` of ``np.float64`` equal those of Python floats, and
    ``np.linalg.norm`` of a 2-vector is ``math.sqrt(x * x + y * y)``."""
    rng = np.random.default_rng(29)
    x = np.concatenate([rng.uniform(-20.0, 20.0, 500), rng.normal(0.0, 300.0, 500), [0.0, -0.0, PI, -PI, TWO_PI]])
    ok = all(float(a % TWO_PI) == b % TWO_PI and float(a**2) == b**2 for a, b in zip(x, x.tolist(), strict=True))
    pairs = np.concatenate([rng.normal(0.0, 1.0, (300, 2)), rng.uniform(-1e-3, 1e-3, (100, 2))])
    return ok and all(float(np.linalg.norm(np.array(p))) == math.sqrt(p[0] * p[0] + p[1] * p[1])
                      for p in pairs.tolist())


def wrap(a: float) -> float:
    """``metadrive.utils.math.wrap_to_pi``: ``a % 2 pi``, less ``2 pi`` above ``pi``."""
    a %= TWO_PI
    if a > PI:
        a -= TWO_PI
    return a


class _Straight:
    __slots__ = ("src", "planar", "sx", "sy", "ex", "ey", "d0", "d1", "l0", "l1")

    def __init__(self, lane: StraightLane) -> None:
        self.src = _straight_sources(lane)
        self.planar = all(np.shape(a) == (2,) for a in self.src)  # else the stock code runs
        self.sx, self.sy = (float(c) for c in lane.start[:2])
        self.ex, self.ey = (float(c) for c in lane.end[:2])
        self.d0, self.d1 = (float(c) for c in lane.direction[:2])
        self.l0, self.l1 = (float(c) for c in lane.direction_lateral[:2])


class _Circular:
    __slots__ = ("src", "cx", "cy", "start_phase", "end_phase", "wrapped_start", "wrapped_end", "radius", "length",
                 "sign", "clockwise", "ends")

    def __init__(self, lane: CircularLane) -> None:
        self.src = _circular_sources(lane)
        self.cx, self.cy = float(lane.center[0]), float(lane.center[1])
        self.start_phase, self.end_phase = float(lane.start_phase), float(lane.end_phase)
        self.wrapped_start, self.wrapped_end = wrap(self.start_phase), wrap(self.end_phase)
        self.radius, self.length, self.sign = float(lane.radius), float(lane.length), lane.direction
        self.clockwise = lane.is_clockwise()
        start, end = self.src[-2:]  # unset while the lane's constructor computes them with position()
        self.ends = None if start is None or end is None else \
            (float(start[0]), float(start[1]), float(end[0]), float(end[1]))


def _straight_sources(lane: StraightLane) -> tuple:
    return lane.start, lane.end, lane.direction, lane.direction_lateral


def _circular_sources(lane: CircularLane) -> tuple:
    d = lane.__dict__
    return (lane.center, lane.radius, lane.start_phase, lane.end_phase, d.get("length"), d.get("start"), d.get("end"))


def prepare(network: Any) -> int:
    """Cache the constants of every straight and circular lane of a built map's road network (re-read where an
    attribute they come from was reassigned since); returns how many lanes it covers. A lane without them (one
    being built, or of another map kind) runs the stock code."""
    count = 0
    for tos in network.graph.values():
        for lane_list in tos.values():
            for lane in lane_list:
                if isinstance(lane, StraightLane):
                    make, sources = _Straight, _straight_sources(lane)
                elif type(lane) is CircularLane:
                    make, sources = _Circular, _circular_sources(lane)
                else:
                    continue
                g = lane.__dict__.get("_pvp_geometry")
                if g is None or any(a is not b for a, b in zip(g.src, sources, strict=True)):
                    lane.__dict__["_pvp_geometry"] = make(lane)
                count += 1
    return count


def straight_local_coordinates(self: StraightLane, position: Any) -> tuple[float, float]:
    g = self.__dict__.get("_pvp_geometry")
    if g is None or not g.planar:
        return _STOCK_STRAIGHT_LOCAL(self, position)
    dx = float(position[0]) - g.sx  # float() first: numpy 2 would do np.float32 - float in float32
    dy = float(position[1]) - g.sy
    return float(dx * g.d0 + dy * g.d1), float(dx * g.l0 + dy * g.l1)


def straight_position(self: StraightLane, longitudinal: Any, lateral: Any) -> np.ndarray:
    if type(longitudinal) not in _SCALARS or type(lateral) not in _SCALARS:
        return _STOCK_STRAIGHT_POSITION(self, longitudinal, lateral)
    g = self.__dict__.get("_pvp_geometry")
    if g is None or not g.planar:
        return _STOCK_STRAIGHT_POSITION(self, longitudinal, lateral)
    s, t = float(longitudinal), float(lateral)
    return np.array([g.sx + s * g.d0 + t * g.l0, g.sy + s * g.d1 + t * g.l1])


def circular_local_coordinates(self: CircularLane, position: Any) -> tuple[float, float]:
    g = self.__dict__.get("_pvp_geometry")
    if g is None or type(self) is not CircularLane:
        return _STOCK_CIRCULAR_LOCAL(self, position)
    dx = float(position[0]) - g.cx
    dy = float(position[1]) - g.cy
    phase = wrap(math.atan2(dy, dx))
    if abs(wrap(phase - g.wrapped_start)) > abs(wrap(phase - g.wrapped_end)):  # nearer the end
        longitudinal = wrap(g.end_phase - phase if g.clockwise else phase - g.end_phase) * g.radius + g.length
    else:
        longitudinal = wrap(g.start_phase - phase if g.clockwise else phase - g.start_phase) * g.radius
    return longitudinal, g.sign * (math.sqrt(dx**2 + dy**2) - g.radius)


def circular_position(self: CircularLane, longitudinal: Any, lateral: Any) -> Vector:
    if type(longitudinal) not in _SCALARS or type(lateral) not in _SCALARS:
        return _STOCK_CIRCULAR_POSITION(self, longitudinal, lateral)
    g = self.__dict__.get("_pvp_geometry")
    if g is None or type(self) is not CircularLane:
        return _STOCK_CIRCULAR_POSITION(self, longitudinal, lateral)
    phi = g.sign * float(longitudinal) / g.radius + g.start_phase
    k = g.radius + float(lateral) * g.sign
    return Vector((g.cx + math.cos(phi) * k, g.cy + math.sin(phi) * k))


def ends(lane: Any) -> tuple[float, float, float, float] | None:
    """(start x, start y, end x, end y) of a straight or circular lane as floats; None for another kind."""
    kind, g = type(lane), lane.__dict__.get("_pvp_geometry")
    if g is None:
        return None
    if kind is StraightLane:
        return (g.sx, g.sy, g.ex, g.ey) if g.planar else None
    return g.ends if kind is CircularLane else None


def is_previous_lane_of(self: Any, target_lane: Any, error_region: float = 1e-1) -> bool:
    """``AbstractLane.is_previous_lane_of``: this lane's end within ``error_region`` of the target's start."""
    mine, theirs = ends(self), ends(target_lane)
    if mine is None or theirs is None:
        return _STOCK_IS_PREVIOUS(self, target_lane, error_region)
    return math.sqrt((mine[2] - theirs[0]) ** 2 + (mine[3] - theirs[1]) ** 2) < error_region


_STOCK_STRAIGHT_LOCAL = StraightLane.local_coordinates
_STOCK_STRAIGHT_POSITION = StraightLane.position
_STOCK_CIRCULAR_LOCAL = CircularLane.local_coordinates
_STOCK_CIRCULAR_POSITION = CircularLane.position
_STOCK_IS_PREVIOUS = StraightLane.is_previous_lane_of  # AbstractLane's
PATCHES = [(StraightLane, "local_coordinates", straight_local_coordinates),
           (StraightLane, "position", straight_position),
           (CircularLane, "local_coordinates", circular_local_coordinates),
           (CircularLane, "position", circular_position)]
