"""The two-agent shared-control environment as a PettingZoo AEC environment.

Each turn ``novice_0`` observes the task observation and proposes ``a_n``; then ``human_0``
observes ``{"observation": obs, "novice_action": a_n, "novice_moved": 1}`` and answers
``{"intervene": 0|1, "action": a_h}``; the environment applies ``a_h if intervene else a_n``.

Both agents' rewards are 0 (the method is reward-free). After the human's move, ``infos`` of both
agents hold the step record of :mod:`pvp_hitl.envs.shared_control` (task reward, cost, success, the
three actions and the three violation labels). Spaces are declared once and returned as the same
objects on every call.

Before the novice has moved in a turn, ``novice_action`` holds a placeholder of the action space
(0 or zeros) that is not a proposal: ``novice_moved`` is then 0. A simulated human playing
``human_0`` reads the task state (what the expert and the oracle need) from :meth:`state_for`.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from pettingzoo import AECEnv

from pvp_hitl.envs.shared_control import SharedControl
from pvp_hitl.envs.viewer import FrameWindow, check_render_mode, present, task_render_mode
from pvp_hitl.tasks import Task, make_task
from pvp_hitl.tasks.base import EpisodeOver

NOVICE, HUMAN = "novice_0", "human_0"


class SharedControlEnv(AECEnv):
    """PettingZoo AEC view of :class:`~pvp_hitl.envs.shared_control.SharedControl`.

    Args:
        task: the task instance the two agents share.
    """

    metadata = {"name": "pvp_hitl_shared_control_v0", "render_modes": ["human", "rgb_array"],
                "is_parallelizable": False}

    def __init__(self, task: Task, render_mode: str | None = None) -> None:
        super().__init__()
        self.task = task
        self.metadata = {**type(self).metadata, "render_fps": task.render_fps}
        self.core = SharedControl(task)
        self.render_mode = check_render_mode(render_mode)
        self._window = FrameWindow(f"pvp-hitl: {task.id}") if render_mode == "human" else None
        self.possible_agents = [NOVICE, HUMAN]
        self._obs_spaces = {
            NOVICE: task.observation_space,
            HUMAN: gym.spaces.Dict({"observation": task.observation_space, "novice_action": task.action_space,
                                    "novice_moved": gym.spaces.Discrete(2)}),
        }
        self._act_spaces = {
            NOVICE: task.action_space,
            HUMAN: gym.spaces.Dict({"intervene": gym.spaces.Discrete(2), "action": task.action_space}),
        }
        self._obs: Any = None
        self._novice_action: Any = None
        self._novice_moved = 0
        self.agents: list[str] = []

    def observation_space(self, agent: str) -> gym.Space:
        return self._obs_spaces[agent]

    def action_space(self, agent: str) -> gym.Space:
        return self._act_spaces[agent]

    def _placeholder_action(self) -> Any:
        space = self.task.action_space
        return 0 if isinstance(space, gym.spaces.Discrete) else np.zeros(space.shape, dtype=space.dtype)

    def reset(self, seed: int | None = None, options: dict | None = None) -> None:
        self._obs, info = self.core.reset(seed=seed)
        self._novice_action = self._placeholder_action()
        self._novice_moved = 0
        self.agents = self.possible_agents[:]
        self.rewards = {a: 0.0 for a in self.agents}
        self._cumulative_rewards = {a: 0.0 for a in self.agents}
        self.terminations = {a: False for a in self.agents}
        self.truncations = {a: False for a in self.agents}
        self.infos = {a: dict(info) for a in self.agents}
        self.agent_selection = NOVICE

    def observe(self, agent: str) -> Any:
        if agent == NOVICE:
            return self._obs
        return {"observation": self._obs, "novice_action": self._novice_action, "novice_moved": self._novice_moved}

    def state_for(self, agent: str = HUMAN) -> Any:
        """The task's current state snapshot for ``human_0`` (what the expert and the oracle read).

        The novice learns from its observation only, so ``novice_0`` has no state accessor.
        """
        if agent != HUMAN:
            raise ValueError(f"state_for: only {HUMAN!r} reads the task state, got {agent!r}")
        return self.core.state

    def step(self, action: Any) -> None:
        if not self.agents:
            raise EpisodeOver("step() called after the episode ended; call reset() first")
        agent = self.agent_selection
        if self.terminations[agent] or self.truncations[agent]:
            self._was_dead_step(action)
            return
        self._cumulative_rewards[agent] = 0.0
        if agent == NOVICE:
            self._novice_action = self.task.check_action(action)
            self._novice_moved = 1
            self.agent_selection = HUMAN
            return
        if not isinstance(action, dict) or set(action) != {"intervene", "action"}:
            raise ValueError(f"human_0's action must be a dict with keys 'intervene' and 'action', got {action!r}")
        self._obs, record = self.core.step(self._novice_action, action["intervene"], action["action"])
        done = record["terminated"] or record["truncated"]
        for a in self.agents:
            self.infos[a] = record
            self.terminations[a] = record["terminated"]
            self.truncations[a] = record["truncated"]
            self.rewards[a] = 0.0
        if not done:
            self._novice_action = self._placeholder_action()
            self._novice_moved = 0
        self.agent_selection = NOVICE
        self._accumulate_rewards()

    def render(self) -> np.ndarray | None:
        return present(self.task.render(), self._window)

    def close(self) -> None:
        if self._window is not None:
            self._window.close()
        self.task.close()


def make_shared_env(task: str, *, seed: int | None = None, render_mode: str | None = None, **task_kwargs: Any):
    """The PettingZoo AEC shared-control environment for ``task`` (a task id), reset with ``seed``
    if one is given."""
    env = SharedControlEnv(make_task(task, render_mode=task_render_mode(render_mode), **task_kwargs),
                           render_mode=render_mode)
    if seed is not None:
        env.reset(seed=seed)
    return env
