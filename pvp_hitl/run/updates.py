"""The learning part of a step (docs/design.md, "The data flow of one step", 7), for one run and for the runs of a
batched group alike: each run samples its own batches with its own generator, in a single run's order."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Protocol

from pvp_hitl.config import RunConfig
from pvp_hitl.learners.base import Learner
from pvp_hitl.learners.buffers import BalancedSampler, Batch


class Run(Protocol):
    """What :func:`learn` reads of a run (a :class:`~pvp_hitl.run.trainer.Trainer`)."""

    cfg: RunConfig
    learner: Learner
    sampler: BalancedSampler
    record: Any  # its RunRecord: the counters, the loggers

    @property
    def counters(self) -> dict[str, Any]: ...


def learn(trainers: Sequence[Run], runs: Sequence[int],
          update: Callable[[list[Batch | None]], Sequence[dict[str, Any] | None]],
          end_of_step: Callable[[list[int]], None]) -> None:
    """The gradient steps of ``trainers[k]`` for each k of ``runs`` at this step (docs/design.md, "The data flow of
    one step", 7): up to ``learner.updates_at(step)`` updates each, each on a fresh batch sampled with the run's own
    generator, in a single run's order (sample, update, sample, ...); a run without a batch stops updating at
    this step. ``update`` takes the batches (None: no update for that run) and returns each run's loss terms (None:
    no update); ``end_of_step`` then gets the runs that updated (DQN moves its target)."""
    todo = {k: trainers[k].learner.updates_at(trainers[k].counters["step"]) for k in runs}
    todo = {k: n for k, n in todo.items() if n > 0}
    updated: set[int] = set()
    done = 0
    while todo:
        batches: list[Batch | None] = [None] * len(trainers)
        for k in list(todo):
            t = trainers[k]
            batches[k] = t.sampler.sample(t.cfg.learner.batch_size, t.learner.generator)
            if batches[k] is None:  # this run's buffers are too small yet: no more updates at this step
                del todo[k]
        if all(b is None for b in batches):
            break
        for k, terms in enumerate(update(batches)):
            if terms is not None:
                updated.add(k)
                trainers[k].record.log_terms(terms)
        done += 1
        todo = {k: n for k, n in todo.items() if n > done}
    end_of_step(sorted(updated))


__all__ = ["Run", "learn"]
