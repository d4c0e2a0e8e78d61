"""Gymnasium ids and PettingZoo constructors for every task (registered on ``import pvp_hitl``).

* ``gym.make("pvp_hitl/MiniGrid-TwoRoom-v0", human={"epsilon": 0.1}, seed=0)``: the novice's env
  (:class:`~pvp_hitl.envs.novice_env.NoviceEnv`) with the human inside, reward 0, the step record in
  ``info``. Any task id works too: ``gym.make("pvp_hitl/task-v0", task="my-task")``. In a fresh
  interpreter ``gym.make("pvp_hitl:pvp_hitl/Highway-v0")`` imports the package first (Gymnasium 1.x has
  no plugin entry point for ids; its ``module:id`` form is the way). ``metadata["render_fps"]`` is the
  task's control rate (:attr:`~pvp_hitl.tasks.base.Task.render_fps`).
* ``pvp_hitl.env("minigrid-tworoom")`` / ``pvp_hitl.raw_env(...)``: the two-agent AEC env, with and
  without PettingZoo's standard wrappers (order enforcement; the bounds assertion needs discrete
  actions for every agent, and the human's action is a dict).

The parallel API is refused on purpose (``metadata["is_parallelizable"] = False``):
the human acts after seeing the novice's proposal, so the two agents cannot act simultaneously.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
from pettingzoo.utils import wrappers

from pvp_hitl.envs.humans import HumanSpec
from pvp_hitl.envs.novice_env import NoviceEnv, make_novice_env
from pvp_hitl.envs.shared_env import SharedControlEnv, make_shared_env

#: gymnasium names of the built-in tasks (``pvp_hitl/<name>-v0``)
GYM_NAMES: dict[str, str] = {
    "minigrid-empty": "MiniGrid-Empty",
    "minigrid-tworoom": "MiniGrid-TwoRoom",
    "minigrid-fourroom": "MiniGrid-FourRoom",
    "highway": "Highway",
    "highway-easy": "Highway-Easy",
    "metadrive": "MetaDrive",
}


def make_gym_env(task: str | None = None, human: HumanSpec = "simulated", seed: int | None = None,
                 render_mode: str | None = None, **task_kwargs: Any) -> NoviceEnv:
    """The entry point of the gymnasium ids (see :func:`~pvp_hitl.envs.novice_env.make_novice_env`)."""
    if task is None:  # the generic id
        from pvp_hitl.tasks import task_ids

        raise ValueError(f'gym.make("pvp_hitl/task-v0") needs task=..., e.g. gym.make("pvp_hitl/task-v0", '
                         f'task="minigrid-tworoom"); known tasks: {", ".join(task_ids())}')
    return make_novice_env(task, human, seed=seed, render_mode=render_mode, **task_kwargs)


def gym_id(task_id: str) -> str:
    """The gymnasium id of a task: ``pvp_hitl/MiniGrid-TwoRoom-v0`` for a built-in one."""
    return f"pvp_hitl/{GYM_NAMES.get(task_id, task_id)}-v0"


def register_gym_ids() -> None:
    """Register every built-in task's id, and the generic ``pvp_hitl/task-v0`` (idempotent)."""
    for task_id in GYM_NAMES:
        name = gym_id(task_id)
        if name not in gym.registry:
            gym.register(name, entry_point=make_gym_env, kwargs={"task": task_id}, disable_env_checker=False)
    if "pvp_hitl/task-v0" not in gym.registry:
        gym.register("pvp_hitl/task-v0", entry_point=make_gym_env)


def raw_env(task: str = "minigrid-tworoom", *, seed: int | None = None, render_mode: str | None = None,
            **task_kwargs: Any) -> SharedControlEnv:
    """The AEC env without wrappers (PettingZoo's ``raw_env`` convention)."""
    return make_shared_env(task, seed=seed, render_mode=render_mode, **task_kwargs)


def env(task: str = "minigrid-tworoom", *, seed: int | None = None, **kwargs: Any) -> wrappers.OrderEnforcingWrapper:
    """The AEC env with PettingZoo's order-enforcing wrapper (PettingZoo's ``env`` convention); reset
    with ``seed`` if one is given."""
    wrapped = wrappers.OrderEnforcingWrapper(raw_env(task, **kwargs))
    if seed is not None:
        wrapped.reset(seed=seed)
    return wrapped
