"""The ``metadrive`` task: MetaDrive's safety benchmark (:class:`MetaDrive`); needs the ``[metadrive]`` extra.

``from pvp_hitl.tasks.metadrive import MetaDrive`` (or ``make_task("metadrive")``) is the public way in; without the
extra (``pip install 'pvp-hitl[metadrive]'``), importing this package raises an ImportError that names it. The modules,
one idea each:

* :mod:`.task`: the task (its rules, observation, teachers and offline mode: the module doc);
* :mod:`.sim`: the simulator, in this process or in a child process;
* :mod:`.expert`: the state snapshot, MetaDrive's PPO expert and the violation oracle;
* :mod:`.planner`: the look-ahead model and the default teacher built on it (IDM with a braking guard);
* :mod:`.fast` (the switch), :mod:`.fast_lanes`, :mod:`.fast_queries`, :mod:`.fast_vehicle`: MetaDrive's
  step with the same floats and less Python.
"""

from pvp_hitl.tasks.metadrive.task import (
    LAST_ACTION,
    OFFLINE_ENV,
    STEER,
    THROTTLE,
    MetaDrive,
    MetaDriveState,
    assets_present,
    enable_offline,
)

__all__ = ["LAST_ACTION", "OFFLINE_ENV", "STEER", "THROTTLE", "MetaDrive", "MetaDriveState", "assets_present",
           "enable_offline"]
