"""The task registry: ``make_task(task_id)`` builds a :class:`~pvp_hitl.tasks.base.Task`.

Known ids (see each module for its configuration and seeds):

* ``minigrid-empty``     MiniGrid-Empty-Random-6x6
* ``minigrid-tworoom``   MiniGrid-MultiRoom-N2-S4
* ``minigrid-fourroom``  MiniGrid-MultiRoom-N4-S5-v1 (the fixed four-room version)
* ``highway``            highway-env: reach a destination through dense mixed-speed traffic (lane changes)
* ``highway-easy``       highway-env: the first highway task (survive 30 s, 15 vehicles), kept for reproducibility
* ``metadrive``          MetaDrive safety benchmark (SafeMetaDriveEnv); needs the ``[metadrive]`` extra
"""

from __future__ import annotations

import importlib
from typing import Any

from pvp_hitl.tasks.base import EpisodeOver, Task

# id -> (module, class name); modules are imported on demand so that an optional simulator is only
# needed by the task that uses it.
_REGISTRY: dict[str, tuple[str, str]] = {
    "minigrid-empty": ("pvp_hitl.tasks.minigrid", "EmptyRandom6x6"),
    "minigrid-tworoom": ("pvp_hitl.tasks.minigrid", "TwoRoom"),
    "minigrid-fourroom": ("pvp_hitl.tasks.minigrid", "FourRoom"),
    "highway": ("pvp_hitl.tasks.highway", "Highway"),
    "highway-easy": ("pvp_hitl.tasks.highway_easy", "HighwayEasy"),
    "metadrive": ("pvp_hitl.tasks.metadrive", "MetaDrive"),
}


def task_ids() -> list[str]:
    """The known task ids."""
    return sorted(_REGISTRY)


def task_class(task_id: str) -> type[Task]:
    """The class implementing ``task_id``; raises ValueError listing the known ids."""
    if task_id not in _REGISTRY:
        raise ValueError(f"unknown task {task_id!r}; known tasks: {', '.join(task_ids())}")
    module, name = _REGISTRY[task_id]
    return getattr(importlib.import_module(module), name)


def make_task(task_id: str, *, render_mode: str | None = None, **task_kwargs: Any) -> Task:
    """Build one instance of the task ``task_id`` (an environment with its expert and oracle)."""
    return task_class(task_id)(render_mode=render_mode, **task_kwargs)


__all__ = ["EpisodeOver", "Task", "make_task", "task_class", "task_ids"]
