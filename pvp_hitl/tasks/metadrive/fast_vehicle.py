"""The fast path's per-vehicle Python: navigation, IDM's leader search, a vehicle's step (see :mod:`.fast`).

Each function computes what the stock one of metadrive 0.4.3 does, every float bit-identical and each expression
in the stock order, reading each value once: the navigation entries without numpy scalars and arrays, each
object's lane, position and local coordinates once in the leader search instead of once per lane considered, the
route's lateral distances once per step, the speed once per throttle command, and the ``engine`` properties
without the import statement they ran per call. Where a vehicle class overrides what a function inlines, the stock
function runs.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from metadrive.component.lane.circular_lane import CircularLane
from metadrive.component.navigation_module.node_network_navigation import NodeNetworkNavigation
from metadrive.component.pg_space import BlockParameterSpace, Parameter
from metadrive.component.vehicle.base_vehicle import BaseVehicle
from metadrive.engine.base_engine import BaseEngine
from metadrive.utils.math import Vector, wrap_to_pi
from panda3d.core import LVector3

_STOCK_INFO = NodeNetworkNavigation._get_info_for_checkpoint
_STOCK_AFTER_STEP = BaseVehicle.after_step
_STOCK_CONVERT = BaseVehicle.convert_to_local_coordinates
_RADIUS_MAX = BlockParameterSpace.CURVE[Parameter.radius].max
_ANGLE_MAX = BlockParameterSpace.CURVE[Parameter.angle].max
_TEN_DEGREES = 10 / 180 * math.pi


def engine_singleton(self: Any) -> Any:
    return BaseEngine.singleton  # get_engine(), without the import statement the stock properties run per call


def position_vector(self: Any) -> Any:
    p = self.origin.getPos()
    return Vector((p[0], p[1]))  # metadrive_vector(self.origin.getPos())


def _clip01(a: Any) -> Any:
    return min(max(a, 0.0), 1.0)  # metadrive.utils.math.clip(a, 0.0, 1.0)


def get_info_for_checkpoint(self: NodeNetworkNavigation, lanes_id: int, ref_lane: Any, ego_vehicle: Any) -> tuple:
    if type(ego_vehicle).convert_to_local_coordinates is not _STOCK_CONVERT:
        return _STOCK_INFO(self, lanes_id, ref_lane, ego_vehicle)
    lane_num, lane_width = self.get_current_lane_num(), self.get_current_lane_width()
    check_point = ref_lane.position(ref_lane.length, (float(lane_num) / 2 - 0.5) * lane_width)
    position = ego_vehicle.position
    dx, dy = float(check_point[0]) - position[0], float(check_point[1]) - position[1]
    dist = math.sqrt(dx**2 + dy**2)
    if dist > self.NAVI_POINT_DIST:
        dx, dy = dx / dist * self.NAVI_POINT_DIST, dy / dist * self.NAVI_POINT_DIST
    # BaseVehicle.convert_to_local_coordinates(dir_vec, 0.0): panda's float32 transform, then (y, -x)
    local = ego_vehicle.origin.getRelativeVector(ego_vehicle.engine.origin, LVector3(dx - 0.0, dy - 0.0, 0.0))
    info = [_clip01((local[1] / self.NAVI_POINT_DIST + 1) / 2), _clip01((-local[0] / self.NAVI_POINT_DIST + 1) / 2)]
    if lanes_id == 0:
        lanes_heading = ref_lane.heading_theta_at(ref_lane.local_coordinates(position)[0])
    else:
        lanes_heading = ref_lane.heading_theta_at(min(self.PRE_NOTIFY_DIST, ref_lane.length))
    bendradius, direction, angle = 0.0, 0.0, 0.0
    if isinstance(ref_lane, CircularLane):
        bendradius = ref_lane.radius / (_RADIUS_MAX + lane_num * lane_width)
        direction, angle = -ref_lane.direction, ref_lane.angle
    info += [_clip01(bendradius), _clip01((direction + 1) / 2), _clip01((np.rad2deg(angle) / _ANGLE_MAX + 1) / 2)]
    return info, lanes_heading, check_point


def get_find_front_back_objs(cls: type, objs: Any, lane: Any, position: Any, max_distance: float,
                             ref_lanes: Any = None) -> Any:
    if ref_lanes is not None:
        assert lane in ref_lanes
    idx = lane.index[-1] if ref_lanes is not None else None
    left_lane = ref_lanes[idx - 1] if ref_lanes is not None and idx > 0 else None
    right_lane = ref_lanes[idx + 1] if ref_lanes is not None and idx + 1 < len(ref_lanes) else None
    rows = [[lane_i, max_distance, max_distance, None, None, False, False, lane_i.local_coordinates(position)[0]]
            if lane_i is not None else None for lane_i in (left_lane, lane, right_lane)]
    others = [(obj, obj.lane, obj.position) for obj in objs]  # each read once: the stock loop reads them per lane
    own_long: dict[int, float] = {}  # an object's longitudinal position on its own lane

    def along(k: int) -> float:
        if k not in own_long:
            own_long[k] = others[k][1].local_coordinates(others[k][2])[0]
        return own_long[k]

    for row in rows:
        if row is None:
            continue
        lane_i, current = row[0], row[7]
        left_long = lane_i.length - current
        for k, (obj, obj_lane, obj_pos) in enumerate(others):  # row: lane, front, back, front obj, back obj, found
            if obj_lane is lane_i:
                long = lane_i.local_coordinates(obj_pos)[0] - current
                if row[1] > long > 0:
                    row[1], row[3], row[5] = long, obj, True
                if long < 0 and abs(long) < row[2]:
                    row[2], row[4], row[6] = abs(long), obj, True
            elif not row[5] and lane_i.is_previous_lane_of(obj_lane):
                long = along(k) + left_long
                if row[1] > long > 0:
                    row[1], row[3] = long, obj
            elif not row[6] and obj_lane.is_previous_lane_of(lane_i):
                long = obj_lane.length - along(k) + current
                if row[2] > long:
                    row[2], row[4] = long, obj
    pick = [(r[3], r[4], r[1], r[2]) if r is not None else (None, None, None, None) for r in rows]
    return cls([p[0] for p in pick], [p[1] for p in pick], [p[2] for p in pick], [p[3] for p in pick])


def after_step(self: BaseVehicle) -> dict:
    cls = type(self)
    if cls.update_dist_to_left_right is not BaseVehicle.update_dist_to_left_right or \
            cls._out_of_route is not BaseVehicle._out_of_route or \
            cls._dist_to_route_left_right is not BaseVehicle._dist_to_route_left_right:
        return _STOCK_AFTER_STEP(self)
    if self.navigation and self.config["navigation_module"]:
        self.navigation.update_localization(self)
    self._state_check()
    left, right = self._dist_to_route_left_right()  # update_dist_to_left_right; _out_of_route reads the same
    self.dist_to_left_side, self.dist_to_right_side = left, right
    step_energy, episode_energy = self._update_energy_consumption()
    self.out_of_route = True if right < 0 or left < 0 else False
    step_info = self._update_overtake_stat()
    my_policy = self.engine.get_policy(self.name)
    step_info.update({"velocity": float(self.speed), "steering": float(self.steering),
                      "acceleration": float(self.throttle_brake), "step_energy": step_energy,
                      "episode_energy": episode_energy,
                      "policy": my_policy.name if my_policy is not None else my_policy})
    if self.navigation is not None and hasattr(self.navigation, "navi_arrow_dir"):
        heading_0, heading_1 = self.navigation.navi_arrow_dir[0], self.navigation.navi_arrow_dir[1]
        straight = abs(wrap_to_pi(heading_0 - heading_1)) < _TEN_DEGREES
        left_turn = right_turn = False
        if not straight:  # np.cross(dir_1, dir_0)[-1] < 0, dir = (cos, sin, 0)
            left_turn = math.cos(heading_1) * math.sin(heading_0) - math.sin(heading_1) * math.cos(heading_0) < 0
            right_turn = not left_turn
        step_info.update({"navigation_command": "forward" if straight else ("left" if left_turn else "right"),
                          "navigation_forward": straight, "navigation_left": left_turn,
                          "navigation_right": right_turn})
    return step_info


def apply_throttle_brake(self: BaseVehicle, throttle_brake: float) -> None:
    max_engine_force = self.config["max_engine_force"]
    max_brake_force = self.config["max_brake_force"]
    system = self.system
    if throttle_brake >= 0:
        force = 0.0 if self.speed_km_h > self.max_speed_km_h else max_engine_force * throttle_brake
        for wheel_index in range(4):  # setBrake / applyEngineForce do not move the car: one speed for all wheels
            system.setBrake(2.0, wheel_index)
            system.applyEngineForce(force, wheel_index)
    elif self.enable_reverse:
        for wheel_index in range(4):
            system.applyEngineForce(max_engine_force * throttle_brake, wheel_index)
            system.setBrake(0, wheel_index)
    else:
        for wheel_index in range(4):
            system.applyEngineForce(0.0, wheel_index)
            system.setBrake(abs(throttle_brake) * max_brake_force, wheel_index)
