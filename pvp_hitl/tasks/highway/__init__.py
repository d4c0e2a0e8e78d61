"""The highway tasks on highway-env: ``highway`` (:class:`Highway`) and ``highway-easy`` (:class:`HighwayEasy`).

``from pvp_hitl.tasks.highway import Highway, HighwayEasy`` (or ``make_task("highway")``) is the public way in;
the modules, one idea each:

* :mod:`.task`: ``highway``, reach a destination through dense mixed-speed traffic (its rules: the module doc);
* :mod:`.easy`: ``highway-easy``, the first highway task, kept as it was;
* :mod:`.sim`: the highway-env simulator both share (:class:`~.sim.HighwayBase`: config, spaces, reset, ``state()``);
* :mod:`.expert`: the state snapshot, the IDM lane-keeping expert and the look-ahead oracle;
* :mod:`.lane_change`: ``highway``'s IDM + MOBIL lane-changing expert and its intent-following oracle;
* :mod:`.observation`: ``highway``'s lane-structured observation;
* :mod:`.fast_road` and :mod:`.road`: highway-env's traffic dynamics and road searches with the same floats.
"""

from pvp_hitl.tasks.highway.easy import HighwayEasy
from pvp_hitl.tasks.highway.lane_change import LaneChangeExpert, LaneChangeOracle
from pvp_hitl.tasks.highway.observation import LANE_OBS_SIZE, lane_observation
from pvp_hitl.tasks.highway.sim import HighwayBase
from pvp_hitl.tasks.highway.task import DEFAULT_CONFIG, STEERING_RANGE, TASK_KEYS, Highway

__all__ = ["DEFAULT_CONFIG", "LANE_OBS_SIZE", "STEERING_RANGE", "TASK_KEYS", "Highway", "HighwayBase", "HighwayEasy",
           "LaneChangeExpert", "LaneChangeOracle", "lane_observation"]
