"""The novice's gymnasium view of shared control: the human is folded inside the environment.

``step(a_n)`` asks the human for ``(intervene, a_h)``, applies the behaviour action and returns
reward 0 (reward-free) with the full step record of :mod:`pvp_hitl.envs.shared_control` in ``info``.

Episode layouts: each ``reset`` draws the task seed of the next episode from the task's
``train_seeds`` (``seeds="train"``, the default) with a generator seeded by ``reset(seed=...)``, or
walks the ``test_seeds`` in order (``seeds="test"``). ``reset(options={"task_seed": k})`` plays the
layout ``k``.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from human_models import Attending, Human
from pvp_hitl.envs.humans import HumanSpec, as_human, resolve_human
from pvp_hitl.envs.shared_control import SharedControl
from pvp_hitl.envs.viewer import FrameWindow, check_render_mode, present, task_render_mode
from pvp_hitl.tasks import Task, make_task


class NoviceEnv(gym.Env):
    """Gymnasium env for the novice; the human decides inside ``step``.

    Args:
        task: the task instance.
        human: the human (see :func:`resolve_human`).
        seeds: "train" to draw episode layouts from the task's training seeds, "val" or "test" to
            walk its validation or test seeds in order.
    """

    metadata = {"render_modes": ["human", "rgb_array"]}

    def __init__(self, task: Task, human: Human, *, seeds: str = "train", render_mode: str | None = None) -> None:
        if seeds not in ("train", "val", "test"):
            raise ValueError(f"seeds must be 'train', 'val' or 'test', got {seeds!r}")
        self.task = task
        self.metadata = {**type(self).metadata, "render_fps": task.render_fps}
        self.human = human = as_human(human)
        self.core = SharedControl(task)
        self.observation_space = task.observation_space
        self.action_space = task.action_space
        self.render_mode = check_render_mode(render_mode) or task.render_mode
        self._window = FrameWindow(f"pvp-hitl: {task.id}") if self.render_mode == "human" else None
        self._seed_set = {"train": task.train_seeds, "val": task.val_seeds, "test": task.test_seeds}[seeds]
        self._sequential = seeds != "train"
        self._rng = np.random.default_rng()
        self._next_index = 0
        self._obs: Any = None
        self.episode = -1
        human.bind(task)
        self._shows_end = isinstance(human, Attending)
        # a human that evaluates C(s, a_n) with the task's own oracle gives the label itself
        self._human_labels = human.oracle is task.oracle

    def get_state(self) -> dict[str, Any]:
        """What a resumed run needs between episodes: the seed generator, the test-seed cursor, the episode."""
        return {"rng": self._rng.bit_generator.state, "next_index": self._next_index, "episode": self.episode}

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore :meth:`get_state` (between episodes)."""
        self._rng.bit_generator.state = state["rng"]
        self._next_index, self.episode = int(state["next_index"]), int(state["episode"])

    def _next_task_seed(self) -> int:
        if self._sequential:
            seed = self._seed_set[self._next_index % len(self._seed_set)]
            self._next_index += 1
            return seed
        return int(self._seed_set[int(self._rng.integers(len(self._seed_set)))])

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[Any, dict]:
        super().reset(seed=seed)
        if seed is not None:
            self._rng = np.random.default_rng(seed)
            self._next_index = 0
        task_seed = (options or {}).get("task_seed")
        if task_seed is None:
            task_seed = self._next_task_seed()
        self.human.reset(seed=None if seed is None else int(self._rng.integers(2**31)))
        self._obs, info = self.core.reset(seed=int(task_seed))
        self.episode += 1
        return self._obs, {**info, "task_seed": int(task_seed)}

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
        if self.task.episode_over:  # before asking a (possibly real) human to act
            self.task.step(action)  # raises EpisodeOver
        action = self.task.check_action(action)  # the human and the record see the same canonical a_n
        decision = self.human.act(self._obs, action, self.core.state)
        known = decision.violation_novice if self._human_labels else None
        self._obs, record = self.core.step(action, decision.intervene, decision.action, violation_novice=known)
        if (record["terminated"] or record["truncated"]) and self._shows_end:
            self.human.episode_end(record)  # a person's window shows how the episode ended
        return self._obs, 0.0, record["terminated"], record["truncated"], record

    @property
    def state(self) -> Any:
        """The task's current state snapshot (what the expert and the oracle read)."""
        return self.core.state

    def render(self) -> np.ndarray | None:
        return present(self.task.render(), self._window)

    def close(self) -> None:
        self.human.close()  # a device window goes first: the simulator may quit pygame
        if self._window is not None:
            self._window.close()
        self.task.close()


def make_novice_env(
    task: str | Task,
    human: HumanSpec = "simulated",
    *,
    seed: int | None = None,
    seeds: str = "train",
    render_mode: str | None = None,
    **task_kwargs: Any,
) -> NoviceEnv:
    """The novice's gymnasium env for ``task`` (an id or a Task instance) with ``human`` inside.

    ``seed`` seeds the simulated human made from a mapping or a name; pass it to ``reset`` as well
    to fix the episode layouts.
    """
    task_obj = make_task(task, render_mode=task_render_mode(render_mode), **task_kwargs) if isinstance(task, str) \
        else task
    return NoviceEnv(task_obj, resolve_human(human, task_obj, seed=seed), seeds=seeds, render_mode=render_mode)


__all__ = ["NoviceEnv", "make_novice_env", "resolve_human"]
