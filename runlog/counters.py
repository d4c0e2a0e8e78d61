"""A run's counters, counted once (docs/design.md, "Runs"): what ``summary.json`` reports about training,
for the run that writes it (:class:`StepCounter`, step by step) and for ``analysis`` reading ``steps.csv``
afterwards (:func:`crash_onsets`, the same rule over a whole log).

A *crash event* is the onset of cost within an episode: a step with cost whose previous step in the same
episode had none (the paper's "number of crashes"); ``total_safety_cost`` counts the cost steps themselves.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def new_counters() -> dict[str, Any]:
    """The counters of a run before its first step (also a checkpoint's ``counters``, as JSON)."""
    return {"step": 0, "episode": 0, "human_steps": 0, "cost": 0.0, "crash_events": 0, "successes": 0,
            "episodes_done": 0, "wall_time": 0.0, "cpu_time": 0.0}


def crash_onset(cost: float, in_cost: bool) -> bool:
    """Whether a step with ``cost`` starts a crash event, ``in_cost`` telling whether the step before it in the
    same episode had cost."""
    return cost > 0 and not in_cost


def crash_onsets(cost: np.ndarray, episode: np.ndarray) -> np.ndarray:
    """:func:`crash_onset` of every row of a step log (its ``cost`` and ``episode`` columns), as booleans."""
    hit = np.asarray(cost, dtype=float) > 0
    episode = np.asarray(episode)
    same_episode = np.r_[False, episode[1:] == episode[:-1]]
    return hit & ~(np.r_[False, hit[:-1]] & same_episode)


class StepCounter:
    """Counts a run's steps and episodes into ``counters`` (a dict of :func:`new_counters`'s keys, updated in place).

    Args:
        counters: the dict to count into (a checkpoint's restores into the same dict).
    """

    def __init__(self, counters: dict[str, Any]) -> None:
        self.counters = counters
        self.in_cost = False  # the previous step of this episode had cost (crash events are onsets)

    def step(self, rec: dict[str, Any], episode_end: bool) -> None:
        """One step of the record ``rec`` (``intervene``, ``cost``); ``episode_end``: it ended its episode."""
        c = self.counters
        c["step"] += 1
        c["human_steps"] += rec["intervene"]
        c["cost"] += rec["cost"]
        c["crash_events"] += crash_onset(rec["cost"], self.in_cost)
        self.in_cost = rec["cost"] > 0 and not episode_end  # a new episode starts fresh

    def end_episode(self, success: Any) -> None:
        """The episode ended (its last record's ``success``): the next step is the next episode's first."""
        c = self.counters
        c["episode"] += 1
        c["episodes_done"] += 1
        c["successes"] += success
        self.in_cost = False

    def new_episode(self) -> None:
        """A run (re)opens at an episode's start: the next step is an episode's first."""
        self.in_cost = False


__all__ = ["StepCounter", "crash_onset", "crash_onsets", "new_counters"]
