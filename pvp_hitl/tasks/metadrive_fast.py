"""Same-result fast paths for the hot Python of a MetaDrive step (metadrive-simulator 0.4.3; issue 29).

A MetaDrive step is ~20 % Bullet physics and ~80 % Python around it, most of it per vehicle (every traffic
vehicle runs IDM and localises itself on the map each step). :func:`enable` replaces these metadrive functions
by ones that compute the same values -- every float bit-identical, each expression in the stock order of
operations (floating-point arithmetic is not associative), the stock ``math`` functions, the same Bullet
queries in the same order -- with less Python around them:

* ``StraightLane`` / ``CircularLane``: ``local_coordinates``, ``position`` and ``is_previous_lane_of`` on
  Python floats, for the lanes of a built map (:mod:`.metadrive_lanes`; :func:`prepare` after each reset);
* ``Lidar.get_surrounding_objects`` (the lidar mask's and IDM's broad-phase query): the contacts' objects
  looked up once each (``get_object_from_node`` read each node's tag three times and built a dict per call);
* ``node_network_navigation.ray_localization``: the lane's local coordinates computed once per hit (the stock
  ``lane.distance`` computes them again);
* ``NodeNetworkNavigation._get_info_for_checkpoint``: the navigation entries without numpy scalars and arrays;
* ``FrontBackObjects.get_find_front_back_objs`` (IDM's leader search): each object's lane, position and
  local coordinates read once instead of once per lane considered;
* ``distance_detector.perceive`` (the lidar's ray loop): the masked-out lasers skipped by index, not tested;
* ``BaseVehicle.after_step``: the route's lateral distances computed once (``update_dist_to_left_right`` and
  ``_out_of_route`` computed the same), the navigation command's cross product as its one scalar component;
  ``BaseVehicle._apply_throttle_brake``: the speed read once instead of once per wheel;
* the ``engine`` properties (of objects, managers, navigation, observations, policies, the env: each ran an
  import statement to call ``get_engine()``) return ``BaseEngine.singleton`` directly; ``BaseObject.position``
  builds its ``Vector`` without the helper call.

Where an input is not the case these cover (another lane or vehicle class, a 3-D lane, debug colours), the
replacement calls the stock function. The patches are process-wide, which is the engine's scope: MetaDrive
allows one engine per process, :class:`~pvp_hitl.tasks.metadrive_sim.Simulator` switches them on when it starts
and off when it closes. They apply only to metadrive 0.4.3 (the code they mirror) and where numpy's ``%`` and
``** 2`` equal Python's (:func:`~pvp_hitl.tasks.metadrive_lanes.numerics_match`, checked once per process);
elsewhere the stock code runs. Side-by-side tests: ``tests/pvp_hitl/tasks/test_metadrive_fast.py``.
"""

from __future__ import annotations

import math
from typing import Any

import metadrive.component.navigation_module.node_network_navigation as navigation_module
import metadrive.component.sensors.distance_detector as detector_module
import numpy as np
from metadrive.base_class.base_object import BaseObject
from metadrive.base_class.base_runnable import BaseRunnable
from metadrive.component.lane.abs_lane import AbstractLane
from metadrive.component.lane.circular_lane import CircularLane
from metadrive.component.lane.straight_lane import StraightLane
from metadrive.component.navigation_module.base_navigation import BaseNavigation
from metadrive.component.navigation_module.node_network_navigation import NodeNetworkNavigation
from metadrive.component.pg_space import BlockParameterSpace, Parameter
from metadrive.component.sensors.lidar import Lidar
from metadrive.component.vehicle.base_vehicle import BaseVehicle
from metadrive.engine.base_engine import BaseEngine
from metadrive.engine.engine_utils import get_engine
from metadrive.envs.base_env import BaseEnv
from metadrive.manager.base_manager import BaseManager
from metadrive.obs.observation_base import BaseObservation
from metadrive.policy.base_policy import BasePolicy
from metadrive.policy.idm_policy import FrontBackObjects
from metadrive.type import MetaDriveType
from metadrive.utils.coordinates_shift import panda_vector
from metadrive.utils.math import Vector, wrap_to_pi
from metadrive.version import VERSION
from panda3d.core import LVector3

from pvp_hitl.tasks import metadrive_lanes as lanes

_MISSING = object()
_saved: dict[tuple[Any, str], Any] = {}  # (owner, name) -> the stock attribute, while the fast path is on
_STOCK_PERCEIVE = detector_module.perceive
_STOCK_RAY_LOCALIZATION = navigation_module.ray_localization
_STOCK_FRONT_BACK = FrontBackObjects.__dict__["get_find_front_back_objs"].__func__
_STOCK_INFO = NodeNetworkNavigation._get_info_for_checkpoint
_STOCK_AFTER_STEP = BaseVehicle.after_step
_STOCK_CONVERT = BaseVehicle.convert_to_local_coordinates
_DISTANCE = AbstractLane.distance
_RADIUS_MAX = BlockParameterSpace.CURVE[Parameter.radius].max
_ANGLE_MAX = BlockParameterSpace.CURVE[Parameter.angle].max
_TEN_DEGREES = 10 / 180 * math.pi


def applies() -> bool:
    """Whether the fast path may run here: metadrive 0.4.3 and numpy's numerics as Python's."""
    return VERSION == "0.4.3" and lanes.numerics_match()


def active() -> bool:
    return bool(_saved)


def prepare(engine: Any) -> None:
    """After a reset: the lane constants of the map now loaded (:func:`.metadrive_lanes.prepare`)."""
    if _saved and engine.current_map is not None:
        lanes.prepare(engine.current_map.road_network)


def _engine(self: Any) -> Any:
    return BaseEngine.singleton  # get_engine(), without the import statement the stock properties run per call


def _position(self: Any) -> Any:
    p = self.origin.getPos()
    return Vector((p[0], p[1]))  # metadrive_vector(self.origin.getPos())


def _clip01(a: Any) -> Any:
    return min(max(a, 0.0), 1.0)  # metadrive.utils.math.clip(a, 0.0, 1.0)


def _object_of(node: Any, engine: Any) -> Any:
    """``metadrive.utils.utils.get_object_from_node``."""
    tag = node.getPythonTag(node.getName())
    if tag is None:
        return None
    name = tag.base_object_name
    if MetaDriveType.is_lane(tag.type_name):
        return engine.current_map.road_network.get_lane(name)
    return engine._spawned_objects[name]  # get_object(name)[name]


def get_surrounding_objects(self: Lidar, vehicle: Any, radius: int = 50) -> set:
    broad_detector = self.get_broad_phase_detector(int(radius))
    broad_detector.setPos(panda_vector(vehicle.position))
    detector = broad_detector.node()
    engine = get_engine()
    objs = set()
    for contact in vehicle.engine.physics_world.dynamic_world.contactTest(detector, True).getContacts():
        node0, node1 = contact.getNode0(), contact.getNode1()
        if node0 == detector:  # [node0, node1].remove(detector): the first one equal to it goes
            node = node1
        elif node1 == detector:
            node = node0
        else:
            raise ValueError("list.remove(x): x not in list")
        obj = _object_of(node, engine)
        if not isinstance(obj, AbstractLane) and obj is not None:
            objs.add(obj)
    if vehicle in objs:
        objs.remove(vehicle)
    return objs


def ray_localization(heading: Any, position: Any, engine: Any, use_heading_filter: bool = True,
                     return_on_lane: bool = False) -> Any:
    on_lane = False
    if len(position) == 3:
        position = position[:2]
    assert len(position) == 2 and len(heading) == 2
    results = engine.physics_world.static_world.rayTestAll(panda_vector(position, 1.0), panda_vector(position, -1.0))
    lane_index_dist = []
    if results.hasHits():
        for res in results.getHits():
            node = res.getNode()
            if not MetaDriveType.is_lane(node.getName()):
                continue
            on_lane = True
            lane = _object_of(node, engine)
            long, lat = lane.local_coordinates(position)
            lane_heading = lane.heading_theta_at(long)
            c, s = math.cos(lane_heading), math.sin(lane_heading)
            cosangle = (c * heading[0] + s * heading[1]) / (math.sqrt(c**2 + s**2)
                                                            * math.sqrt(heading[0] ** 2 + heading[1] ** 2))
            if use_heading_filter and not cosangle > 0:
                continue
            if type(lane).distance is _DISTANCE:  # abs_lane's L1 distance, of the coordinates just computed
                a, b = long - lane.length, 0 - long
                distance = abs(lat) + (a if a > 0 else 0) + (b if b > 0 else 0)
            else:
                distance = lane.distance(position)
            lane_index_dist.append((lane, lane.index, distance))
    ret = sorted(lane_index_dist, key=lambda k: k[2]) if lane_index_dist else []
    return (ret, on_lane) if return_on_lane else ret


def _get_info_for_checkpoint(self: NodeNetworkNavigation, lanes_id: int, ref_lane: Any, ego_vehicle: Any) -> tuple:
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


def perceive(cloud_points: np.ndarray, detector_mask: Any, mask: Any, lidar_range: np.ndarray, perceive_distance: Any,
             heading_theta: float, vehicle_position_x: float, vehicle_position_y: float, num_lasers: int, height: float,
             physics_world: Any, extra_filter_node: Any, require_colors: bool, ANGLE_FACTOR: Any, MARK_COLOR0: Any,  # noqa: N803
             MARK_COLOR1: Any, MARK_COLOR2: Any) -> tuple:  # noqa: N803 - the stock keywords
    """``distance_detector.perceive`` without debug colours: only the lasers the mask lets through are cast."""
    if require_colors:
        return _STOCK_PERCEIVE(cloud_points, detector_mask, mask, lidar_range, perceive_distance, heading_theta,
                               vehicle_position_x, vehicle_position_y, num_lasers, height, physics_world,
                               extra_filter_node, require_colors, ANGLE_FACTOR, MARK_COLOR0, MARK_COLOR1, MARK_COLOR2)
    cloud_points.fill(1.0)
    detected_objects = []
    start = (vehicle_position_x, vehicle_position_y, height)  # metadrive.utils.math.panda_vector
    ranges = lidar_range.tolist()
    lasers = range(num_lasers) if detector_mask is None else np.flatnonzero(detector_mask[:num_lasers]).tolist()
    for i in lasers:
        angle = ranges[i] + heading_theta  # metadrive.utils.math.get_laser_end
        end = (perceive_distance * math.cos(angle) + vehicle_position_x,
               perceive_distance * math.sin(angle) + vehicle_position_y, height)
        result = physics_world.rayTestClosest(start, end, mask)
        node = result.getNode()
        if node in extra_filter_node:  # the ray hit the vehicle itself: the nearest other hit
            for hit in sorted(physics_world.rayTestAll(start, end, mask).getHits(), key=lambda r: r.getHitFraction()):
                if hit.getNode() in extra_filter_node:
                    continue
                detected_objects.append(hit)
                cloud_points[i] = hit.getHitFraction()
                break
        else:
            cloud_points[i] = result.getHitFraction()
            if node:
                detected_objects.append(result)
    return cloud_points, detected_objects, []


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


def _apply_throttle_brake(self: BaseVehicle, throttle_brake: float) -> None:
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


PATCHES = [*lanes.PATCHES,
           (StraightLane, "is_previous_lane_of", lanes.is_previous_lane_of),
           (CircularLane, "is_previous_lane_of", lanes.is_previous_lane_of),
           (Lidar, "get_surrounding_objects", get_surrounding_objects),
           (navigation_module, "ray_localization", ray_localization),
           (NodeNetworkNavigation, "_get_info_for_checkpoint", _get_info_for_checkpoint),
           (FrontBackObjects, "get_find_front_back_objs", classmethod(get_find_front_back_objs)),
           (detector_module, "perceive", perceive),
           (BaseVehicle, "after_step", after_step),
           (BaseVehicle, "_apply_throttle_brake", _apply_throttle_brake),
           (BaseObject, "position", property(_position)),
           *((owner, "engine", property(_engine))
             for owner in (BaseRunnable, BaseManager, BaseNavigation, BaseObservation, BasePolicy, BaseEnv))]


def enable(on: bool = True) -> bool:
    """Switch the fast path on (where :func:`applies`) or back to the stock code; returns whether it is on."""
    on = on and applies()
    for owner, name, fast in PATCHES:
        key = (owner, name)
        if on and key not in _saved:
            _saved[key] = vars(owner).get(name, _MISSING)
            setattr(owner, name, fast)
        elif not on and key in _saved:
            stock = _saved.pop(key)
            if stock is _MISSING:
                delattr(owner, name)
            else:
                setattr(owner, name, stock)
    return on
