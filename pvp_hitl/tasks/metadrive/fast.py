"""Same-result fast paths for the hot Python of a MetaDrive step (metadrive-simulator 0.4.3; issue 29).

Most of a MetaDrive step is Python around Bullet's physics, much of it per vehicle (every traffic vehicle runs
IDM and localises itself on the map each step; the profile is in ``bench/README.md``, "MetaDrive's simulator and
evaluation at about half the CPU time"). :func:`enable` replaces these metadrive functions by ones that compute
the same values -- every float bit-identical, each expression in the stock order of operations (floating-point
arithmetic is not associative), the stock ``math`` functions, the same Bullet queries in the same order -- with
less Python around them (the lanes in :mod:`.fast_lanes`, the Bullet queries in :mod:`.fast_queries`, the
per-vehicle code in :mod:`.fast_vehicle`; this module is the switch):

* ``StraightLane`` / ``CircularLane``: ``local_coordinates``, ``position`` and ``is_previous_lane_of`` on
  Python floats, for the lanes of a built map (:mod:`.fast_lanes`; :func:`prepare` after each reset);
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
allows one engine per process, :class:`~pvp_hitl.tasks.metadrive.sim.Simulator` switches them on when it starts
and off when it closes. They apply only to metadrive 0.4.3 (the code they mirror) and where numpy's ``%`` and
``** 2`` equal Python's (:func:`~pvp_hitl.tasks.metadrive.fast_lanes.numerics_match`, checked once per process);
elsewhere the stock code runs. Side-by-side tests: ``tests/pvp_hitl/tasks/metadrive/test_fast.py``.
"""

from __future__ import annotations

from typing import Any

import metadrive.component.navigation_module.node_network_navigation as navigation_module
import metadrive.component.sensors.distance_detector as detector_module
from metadrive.base_class.base_object import BaseObject
from metadrive.base_class.base_runnable import BaseRunnable
from metadrive.component.lane.circular_lane import CircularLane
from metadrive.component.lane.straight_lane import StraightLane
from metadrive.component.navigation_module.base_navigation import BaseNavigation
from metadrive.component.navigation_module.node_network_navigation import NodeNetworkNavigation
from metadrive.component.sensors.lidar import Lidar
from metadrive.component.vehicle.base_vehicle import BaseVehicle
from metadrive.envs.base_env import BaseEnv
from metadrive.manager.base_manager import BaseManager
from metadrive.obs.observation_base import BaseObservation
from metadrive.policy.base_policy import BasePolicy
from metadrive.policy.idm_policy import FrontBackObjects
from metadrive.version import VERSION

from pvp_hitl.tasks.metadrive import fast_lanes as lanes
from pvp_hitl.tasks.metadrive import fast_queries as queries
from pvp_hitl.tasks.metadrive import fast_vehicle as vehicle

_MISSING = object()
_saved: dict[tuple[Any, str], Any] = {}  # (owner, name) -> the stock attribute, while the fast path is on


def applies() -> bool:
    """Whether the fast path may run here: metadrive 0.4.3 and numpy's numerics as Python's."""
    return VERSION == "0.4.3" and lanes.numerics_match()


def active() -> bool:
    return bool(_saved)


def prepare(engine: Any) -> None:
    """After a reset: the lane constants of the map now loaded (:func:`.fast_lanes.prepare`)."""
    if _saved and engine.current_map is not None:
        lanes.prepare(engine.current_map.road_network)


PATCHES = [*lanes.PATCHES,
           (StraightLane, "is_previous_lane_of", lanes.is_previous_lane_of),
           (CircularLane, "is_previous_lane_of", lanes.is_previous_lane_of),
           (Lidar, "get_surrounding_objects", queries.get_surrounding_objects),
           (navigation_module, "ray_localization", queries.ray_localization),
           (NodeNetworkNavigation, "_get_info_for_checkpoint", vehicle.get_info_for_checkpoint),
           (FrontBackObjects, "get_find_front_back_objs", classmethod(vehicle.get_find_front_back_objs)),
           (detector_module, "perceive", queries.perceive),
           (BaseVehicle, "after_step", vehicle.after_step),
           (BaseVehicle, "_apply_throttle_brake", vehicle.apply_throttle_brake),
           (BaseObject, "position", property(vehicle.position_vector)),
           *((owner, "engine", property(vehicle.engine_singleton))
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
