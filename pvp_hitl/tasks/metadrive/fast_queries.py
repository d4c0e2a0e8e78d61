"""The fast path's Bullet queries: the lidar's broad phase and ray loop, the lane localisation (see :mod:`.fast`).

Each function computes what the stock one of metadrive 0.4.3 does, with the same Bullet queries in the same order
and the same floats, and less Python around them: the contacts' objects looked up once each, the lane's local
coordinates computed once per hit, the masked-out lasers skipped by index. Where an input is not the case covered
(debug colours, another lane class) the stock function runs.
"""

from __future__ import annotations

import math
from typing import Any

import metadrive.component.sensors.distance_detector as detector_module
import numpy as np
from metadrive.component.lane.abs_lane import AbstractLane
from metadrive.component.sensors.lidar import Lidar
from metadrive.engine.engine_utils import get_engine
from metadrive.type import MetaDriveType
from metadrive.utils.coordinates_shift import panda_vector

_STOCK_PERCEIVE = detector_module.perceive
_DISTANCE = AbstractLane.distance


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
