"""MetaDrive's lane geometry with the stock floats and without numpy scalars (issue 29; see :mod:`.metadrive_fast`).

metadrive 0.4.3's ``StraightLane`` and ``CircularLane`` keep their constants in numpy arrays and scalars, so
every ``local_coordinates`` / ``position`` / ``is_previous_lane_of`` call indexes arrays and does numpy scalar
arithmetic (with five ``wrap_to_pi`` calls per circular ``local_coordinates``): together the largest single
share of a MetaDrive step's Python. The functions here compute the same expressions, in the same order, on the
same values held as Python floats. IEEE doubles give the same ``+ - * /`` whatever the wrapper type, ``math``
functions are those of the stock code, and the two numpy operations whose Python counterpart is a different
routine -- ``%`` and ``** 2`` of ``np.float64`` -- are checked against Python's once per process
(:func:`numerics_match`). The constants of a lane are cached on it (``_pvp_geometry``) together with the
objects they were read from, and re-read whenever one of those attributes has been reassigned (map building
does that: ``update_properties``, ``reset_start_end``).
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
    """Whether, here, ``%`` (by 2 pi) and ``** 2`` of ``np.float64`` equal those of Python floats."""
    rng = np.random.default_rng(29)
    x = np.concatenate([rng.uniform(-20.0, 20.0, 500), rng.normal(0.0, 300.0, 500), [0.0, -0.0, PI, -PI, TWO_PI]])
    return all(float(a % TWO_PI) == b % TWO_PI and float(a**2) == b**2 for a, b in zip(x, x.tolist(), strict=True))


def wrap(a: float) -> float:
    """``metadrive.utils.math.wrap_to_pi``: ``a % 2 pi``, less ``2 pi`` above ``pi``."""
    a %= TWO_PI
    if a > PI:
        a -= TWO_PI
    return a


class _Straight:
    __slots__ = ("src", "planar", "sx", "sy", "ex", "ey", "d0", "d1", "l0", "l1")

    def __init__(self, lane: StraightLane) -> None:
        self.src = (lane.start, lane.end, lane.direction, lane.direction_lateral)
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


def _circular_sources(lane: CircularLane) -> tuple:
    d = lane.__dict__
    return (lane.center, lane.radius, lane.start_phase, lane.end_phase, d.get("length"), d.get("start"), d.get("end"))


def straight(lane: StraightLane) -> _Straight:
    """The cached constants of a straight lane, re-read if its arrays were replaced."""
    g = lane.__dict__.get("_pvp_geometry")
    if g is None or g.src[0] is not lane.start or g.src[1] is not lane.end or g.src[2] is not lane.direction \
            or g.src[3] is not lane.direction_lateral:
        g = lane.__dict__["_pvp_geometry"] = _Straight(lane)
    return g


def circular(lane: CircularLane) -> _Circular:
    """The cached constants of a circular lane, re-read if one of them was reassigned."""
    g = lane.__dict__.get("_pvp_geometry")
    if g is None or any(a is not b for a, b in zip(g.src, _circular_sources(lane), strict=True)):
        g = lane.__dict__["_pvp_geometry"] = _Circular(lane)
    return g


def straight_local_coordinates(self: StraightLane, position: Any) -> tuple[float, float]:
    g = straight(self)
    if not g.planar:
        return _STOCK_STRAIGHT_LOCAL(self, position)
    dx = float(position[0]) - g.sx  # float() first: numpy 2 would do np.float32 - float in float32
    dy = float(position[1]) - g.sy
    return float(dx * g.d0 + dy * g.d1), float(dx * g.l0 + dy * g.l1)


def straight_position(self: StraightLane, longitudinal: Any, lateral: Any) -> np.ndarray:
    if type(longitudinal) not in _SCALARS or type(lateral) not in _SCALARS:
        return _STOCK_STRAIGHT_POSITION(self, longitudinal, lateral)
    g = straight(self)
    if not g.planar:
        return _STOCK_STRAIGHT_POSITION(self, longitudinal, lateral)
    s, t = float(longitudinal), float(lateral)
    return np.array([g.sx + s * g.d0 + t * g.l0, g.sy + s * g.d1 + t * g.l1])


def circular_local_coordinates(self: CircularLane, position: Any) -> tuple[float, float]:
    g = circular(self)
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
    g = circular(self)
    phi = g.sign * float(longitudinal) / g.radius + g.start_phase
    k = g.radius + float(lateral) * g.sign
    return Vector((g.cx + math.cos(phi) * k, g.cy + math.sin(phi) * k))


def ends(lane: Any) -> tuple[float, float, float, float] | None:
    """(start x, start y, end x, end y) of a straight or circular lane as floats; None for another kind."""
    kind = type(lane)
    if kind is StraightLane:
        g = straight(lane)
        return (g.sx, g.sy, g.ex, g.ey) if g.planar else None
    if kind is CircularLane:
        return circular(lane).ends
    return None


def is_previous_lane_of(self: Any, target_lane: Any, error_region: float = 1e-1) -> bool:
    """``AbstractLane.is_previous_lane_of``: this lane's end within ``error_region`` of the target's start."""
    mine, theirs = ends(self), ends(target_lane)
    if mine is None or theirs is None:
        return _STOCK_IS_PREVIOUS(self, target_lane, error_region)
    return math.sqrt((mine[2] - theirs[0]) ** 2 + (mine[3] - theirs[1]) ** 2) < error_region


_STOCK_STRAIGHT_LOCAL = StraightLane.local_coordinates
_STOCK_STRAIGHT_POSITION = StraightLane.position
_STOCK_CIRCULAR_POSITION = CircularLane.position
_STOCK_IS_PREVIOUS = StraightLane.is_previous_lane_of  # AbstractLane's
PATCHES = [(StraightLane, "local_coordinates", straight_local_coordinates),
           (StraightLane, "position", straight_position),
           (CircularLane, "local_coordinates", circular_local_coordinates),
           (CircularLane, "position", circular_position)]
