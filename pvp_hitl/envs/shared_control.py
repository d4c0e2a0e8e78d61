"""The shared-control step (docs/design.md, "The data flow of one step"), shared by the AEC
environment and the novice's gymnasium view.

One call of :meth:`SharedControl.step` takes the novice's proposal ``a_n`` and the human's answer
``(intervene, a_h)``, applies the behaviour action ``a = a_h if intervene else a_n`` and returns the
per-step record (:data:`runlog.schema.RECORD_KEYS`):

    t, intervene, takeover_start, violation_novice = C(s,a_n), violation_human = C(s,a_h),
    violation_behavior = C(s,a), reward, cost, success, route_completion, terminated, truncated,
    action_novice, action_human, action_behavior
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pvp_hitl.tasks.base import Task
from runlog.schema import RECORD_KEYS


class SharedControl:
    """Novice and human sharing one task instance.

    Args:
        task: the task instance; its oracle labels every step.
    """

    def __init__(self, task: Task) -> None:
        self.task = task
        self.oracle = task.oracle
        self.state: Any = None
        self.t = 0
        self._was_intervening = False

    def reset(self, *, seed: int | None = None) -> tuple[Any, dict]:
        obs, info = self.task.reset(seed=seed)
        self.state = self.task.state()
        self.t = 0
        self._was_intervening = False
        return obs, info

    def step(
        self, novice_action: Any, intervene: Any, human_action: Any, *, violation_novice: bool | None = None
    ) -> tuple[Any, dict]:
        """Apply one shared-control step; returns the new observation and the step record.

        ``violation_novice`` is C(s, a_n) if the caller has already evaluated it with this task's
        oracle for the same state and canonical ``novice_action`` (the simulated human has); the
        oracle is then not asked twice. C(s, a_h) is not re-evaluated when a_h = a_n either.
        """
        task, state = self.task, self.state
        if task.episode_over:
            task.step(novice_action)  # raises EpisodeOver with the task's message
        a_n = task.check_action(novice_action)
        a_h = task.check_action(human_action)
        if intervene not in (0, 1):  # also accepts bools and numpy integers
            raise ValueError(f"intervene must be 0 or 1, got {intervene!r}")
        intervene = bool(intervene)
        c_n = self.oracle(state, a_n) if violation_novice is None else violation_novice
        c_h = c_n if _same_action(a_h, a_n) else self.oracle(state, a_h)
        action = a_h if intervene else a_n
        obs, reward, terminated, truncated, info = task.apply_checked(action)  # both actions are validated above
        record = {
            "t": self.t,
            "intervene": intervene,
            "takeover_start": intervene and not self._was_intervening,
            "violation_novice": c_n,
            "violation_human": c_h,
            "violation_behavior": c_h if intervene else c_n,
            "reward": reward,
            "cost": info["cost"],
            "success": info["success"],
            "route_completion": info["route_completion"],
            "terminated": terminated,
            "truncated": truncated,
            "action_novice": a_n,
            "action_human": a_h,
            "action_behavior": action,
        }
        self._was_intervening = intervene
        self.t += 1
        if not (terminated or truncated):
            self.state = task.state()
        return obs, record


def _same_action(a: Any, b: Any) -> bool:
    """Equal canonical actions (ints, or float32 arrays compared by value)."""
    if isinstance(a, np.ndarray):
        return a is b or bool(np.array_equal(a, b))
    return a == b


__all__ = ["RECORD_KEYS", "SharedControl"]
