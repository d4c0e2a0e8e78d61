"""The task registry: ``make_task(task_id)`` builds a :class:`~pvp_hitl.tasks.base.Task`.

Built-in ids (see each module for its configuration and seeds):

* ``minigrid-empty``     MiniGrid-Empty-Random-6x6
* ``minigrid-tworoom``   MiniGrid-MultiRoom-N2-S4
* ``minigrid-fourroom``  MiniGrid-MultiRoom-N4-S5-v1 (the fixed four-room version)
* ``highway``            highway-env: reach a destination through dense mixed-speed traffic (lane changes)
* ``highway-easy``       highway-env: the first highway task (survive 30 s, 15 vehicles), kept for reproducibility
* ``metadrive``          MetaDrive safety benchmark (SafeMetaDriveEnv); needs the ``[metadrive]`` extra

Your own tasks (the contract is in ``docs/tasks.md``) join in one of two ways, and are then known
to ``make_task``, the CLI, sweeps and the gymnasium ids alike:

* :func:`register_task` ``("my-task", MyTask)`` or ``("my-task", "my_package.tasks:MyTask")`` in
  your code (a sweep's worker processes see it only if the registering module is imported there:
  prefer the next one for sweeps and for the ``pvp-hitl`` command line);
* an entry point in your package's metadata, group ``pvp_hitl.tasks``:
  ``my-task = "my_package.tasks:MyTask"``.

A task id is never imported on its own: a ``"module:Class"`` id (e.g. ``task = "evil:Task"`` in a
run's ``config.toml``) resolves only if that path (or that class) was registered in one of these two
ways, so reading a config, resuming or evaluating a run imports no module the user did not register.
"""

from __future__ import annotations

import importlib
from importlib.metadata import entry_points
from typing import Any

from pvp_hitl.tasks.base import EpisodeOver, Task

ENTRY_POINT_GROUP = "pvp_hitl.tasks"
# id -> "module:Class" (imported on demand, so an optional simulator is only needed by its task) or a class
_REGISTRY: dict[str, str | type[Task]] = {
    "minigrid-empty": "pvp_hitl.tasks.minigrid:EmptyRandom6x6",
    "minigrid-tworoom": "pvp_hitl.tasks.minigrid:TwoRoom",
    "minigrid-fourroom": "pvp_hitl.tasks.minigrid:FourRoom",
    "highway": "pvp_hitl.tasks.highway:Highway",
    "highway-easy": "pvp_hitl.tasks.highway:HighwayEasy",
    "metadrive": "pvp_hitl.tasks.metadrive:MetaDrive",
}
_entry_points_loaded = False


def register_task(task_id: str, task: str | type[Task], *, overwrite: bool = False) -> None:
    """Make ``task`` (a :class:`Task` subclass, or ``"module:Class"``) known as ``task_id``."""
    if not isinstance(task_id, str) or not task_id or ":" in task_id:
        raise ValueError(f"a task id must be a non-empty string without ':', got {task_id!r}")
    if isinstance(task, str):
        if task.count(":") != 1:
            raise ValueError(f"task {task_id!r}: give a Task subclass or 'module:Class', got {task!r}")
    elif not (isinstance(task, type) and issubclass(task, Task)):
        raise ValueError(f"task {task_id!r}: {task!r} is not a subclass of pvp_hitl.tasks.Task")
    _load_entry_points()
    if task_id in _REGISTRY and not overwrite and _REGISTRY[task_id] != task:
        raise ValueError(f"task id {task_id!r} is taken (by {_REGISTRY[task_id]!r}); pass overwrite=True to replace it")
    _REGISTRY[task_id] = task


def _load_entry_points() -> None:
    global _entry_points_loaded
    if _entry_points_loaded:
        return
    _entry_points_loaded = True
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        _REGISTRY.setdefault(ep.name, ep.value)


def task_ids() -> list[str]:
    """The known task ids (built-in, registered and from entry points)."""
    _load_entry_points()
    return sorted(_REGISTRY)


def _import(path: str, task_id: str) -> type[Task]:
    module, _, name = path.partition(":")
    try:
        cls = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as err:
        raise ValueError(f"task {task_id!r}: cannot import {path!r} ({err})") from err
    if not (isinstance(cls, type) and issubclass(cls, Task)):
        raise ValueError(f"task {task_id!r}: {path!r} is not a subclass of pvp_hitl.tasks.Task")
    return cls


def _registered_path(path: str) -> str | type[Task] | None:
    """The registry entry whose ``"module:Class"`` is ``path`` (registered as a string or as that class)."""
    for entry in _REGISTRY.values():
        if entry == path or (isinstance(entry, type) and f"{entry.__module__}:{entry.__qualname__}" == path):
            return entry
    return None


def task_class(task_id: str) -> type[Task]:
    """The class implementing the registered ``task_id``; raises ValueError listing the known ids.

    A ``"module:Class"`` id resolves only if that path was registered (:func:`register_task` or an entry
    point): nothing is imported from a config's ``task`` alone (see the module docstring)."""
    _load_entry_points()
    entry = _REGISTRY.get(task_id) if isinstance(task_id, str) else None
    if entry is None and isinstance(task_id, str) and ":" in task_id:
        entry = _registered_path(task_id)
        if entry is None:
            raise ValueError(
                f"task {task_id!r} is a module:Class path that no code registered; pvp-hitl imports no module "
                f"named by a config. Register it first: pvp_hitl.register_task('my-task', {task_id!r}) in your "
                f"code before the call, or an entry point in the group {ENTRY_POINT_GROUP!r} of your package "
                f"(my-task = {task_id!r}), then use the id; known tasks: {', '.join(task_ids())}")
    if entry is None:
        raise ValueError(f"unknown task {task_id!r}; known tasks: {', '.join(task_ids())}")
    return _import(entry, task_id) if isinstance(entry, str) else entry


def is_known(task_id: str) -> bool:
    """True if :func:`task_class` can resolve ``task_id`` (a registered id)."""
    try:
        task_class(task_id)
    except ValueError:
        return False
    return True


def make_task(task_id: str, *, render_mode: str | None = None, **task_kwargs: Any) -> Task:
    """Build one instance of the task ``task_id`` (an environment with its expert and oracle)."""
    return task_class(task_id)(render_mode=render_mode, **task_kwargs)


__all__ = ["ENTRY_POINT_GROUP", "EpisodeOver", "Task", "is_known", "make_task", "register_task", "task_class",
           "task_ids"]
