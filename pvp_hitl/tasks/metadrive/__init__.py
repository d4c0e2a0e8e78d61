"""The ``metadrive`` task: MetaDrive's safety benchmark (:class:`MetaDrive`); needs the ``[metadrive]`` extra.

``from pvp_hitl.tasks.metadrive import MetaDrive`` (or ``make_task("metadrive")``) is the public way in. The task's
names load on first use, so the modules that never touch the simulator (:mod:`.expert`, :mod:`.planner`) import
without the extra; asking for the task without it (``pip install 'pvp-hitl[metadrive]'``) raises an ImportError
that names the extra. The modules, one idea each:

* :mod:`.task`: the task (its rules, observation, teachers and offline mode: the module doc);
* :mod:`.sim`: the simulator, in this process or in a child process;
* :mod:`.expert`: the state snapshot, MetaDrive's PPO expert and the violation oracle;
* :mod:`.planner`: the look-ahead model and the default teacher built on it (IDM with a braking guard);
* :mod:`.fast` (the switch), :mod:`.fast_lanes`, :mod:`.fast_queries`, :mod:`.fast_vehicle`: MetaDrive's
  step with the same floats and less Python.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["LAST_ACTION", "OFFLINE_ENV", "STEER", "THROTTLE", "MetaDrive", "MetaDriveState", "assets_present",
           "enable_offline"]


def __getattr__(name: str) -> Any:
    """The task module's public names, imported on first use (PEP 562)."""
    if name in __all__:
        return getattr(importlib.import_module("pvp_hitl.tasks.metadrive.task"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
