"""Evaluations in worker processes (``eval.workers > 0``; docs/design.md, "Runs").

An evaluation needs only the novice's weights, the task and its seeds, so the training process can hand
a snapshot of the weights to a worker and go on training while the worker plays the validation and the
test episodes: a run then uses a second core instead of pausing at every evaluation. Each worker builds
the task and the learner once and loads every snapshot into that learner; the episodes are those an
in-process evaluation plays (:func:`pvp_hitl.run.evaluation.evaluate`), so the rows are the same.

The trainer collects finished evaluations in submission order (:meth:`EvalPool.ready`) after every step,
and waits for all of them (:meth:`EvalPool.drain`) before a checkpoint and before the summary, so a
checkpoint always holds every evaluation up to its step and a resumed run sees what it would have seen.
"""

from __future__ import annotations

import io
import math
import multiprocessing
import signal
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from typing import Any

import torch

from pvp_hitl.run.evaluation import SPLITS, evaluate_splits

# per worker process: (config key, (task, learner)) of the last run it evaluated for
_CACHE: dict[str, Any] = {}


def _init_worker() -> None:
    torch.set_num_threads(1)  # small networks: one thread (docs/design.md, "Precision and device")
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a Ctrl-C reaches the whole process group: the trainer stops us


def _snapshot_scores(cfg_dict: dict[str, Any], make_task: Callable[[], Any] | None, weights: bytes, episodes: int,
                     split: str) -> dict[str, float]:
    """In a worker: the scores of the weights ``weights`` (a ``torch.save`` of ``learner.weights()``)."""
    from pvp_hitl.config import RunConfig
    from pvp_hitl.learners.registry import build_learner
    from pvp_hitl.learners.variants import resolve_run_config, variant
    from pvp_hitl.run.evaluation import evaluate
    from pvp_hitl.run.policy import load_weights
    from pvp_hitl.tasks import make_task as make_named_task

    key = repr(sorted(cfg_dict.items())) + repr(make_task)
    if _CACHE.get("key") != key:
        cfg = RunConfig.from_dict(cfg_dict)
        task = make_task() if make_task is not None else make_named_task(cfg.task, **(cfg.task_options or {}))
        v = variant(cfg.algo, task.discrete)
        cfg = resolve_run_config(cfg, v)
        _CACHE.update(key=key, task=task, learner=build_learner(cfg, v, task.observation_space, task.action_space))
    task, learner = _CACHE["task"], _CACHE["learner"]
    load_weights(learner, torch.load(io.BytesIO(weights), map_location="cpu", weights_only=True), "a snapshot")
    return evaluate(task, lambda o: learner.act(o, explore=False, step=0), episodes, split)


class EvalPool:
    """Worker processes that evaluate snapshots of a run's weights.

    Args:
        cfg_dict: the run's resolved config (``RunConfig.to_dict()``).
        workers: the number of worker processes (≥ 1).
        make_task: a picklable callable building the evaluation task (a task class); None: the task
            named in the config.
    """

    def __init__(self, cfg_dict: dict[str, Any], workers: int, make_task: Callable[[], Any] | None = None) -> None:
        if workers < 1:
            raise ValueError(f"eval.workers must be >= 1 for an evaluation pool, got {workers}")
        context = multiprocessing.get_context("forkserver")
        self._executor = ProcessPoolExecutor(workers, mp_context=context, initializer=_init_worker)
        self._cfg, self._make_task = cfg_dict, make_task
        self._pending: deque[tuple[int, bytes, dict[str, float], list[Future]]] = deque()

    def submit(self, step: int, weights: dict[str, torch.Tensor], extra: dict[str, float], episodes: int) -> None:
        """Evaluate ``weights`` (taken at ``step``) on every split; ``extra`` goes into each row (the Q values)."""
        buffer = io.BytesIO()
        torch.save({k: v.detach().clone() for k, v in weights.items()}, buffer)
        blob = buffer.getvalue()
        futures = [self._executor.submit(_snapshot_scores, self._cfg, self._make_task, blob, episodes, split)
                   for split in SPLITS]
        self._pending.append((step, blob, extra, futures))

    def ready(self, wait: bool = False) -> list[tuple[list[dict[str, Any]], bytes]]:
        """The finished evaluations, oldest first, each as (its rows, one per split; its weights as bytes);
        an evaluation is returned only after every earlier one. With ``wait``, all of them."""
        done = []
        while self._pending and (wait or all(f.done() for f in self._pending[0][3])):
            step, blob, extra, futures = self._pending.popleft()
            rows = [{"step": step, "split": split, **f.result(), **extra} for split, f in zip(SPLITS, futures,
                                                                                              strict=True)]
            done.append((rows, blob))
        return done

    def __len__(self) -> int:
        return len(self._pending)

    def close(self) -> None:
        """Stop the workers (pending evaluations are dropped: call ``ready(wait=True)`` first to keep them)."""
        self._executor.shutdown(wait=True, cancel_futures=True)


class Evaluator:
    """A run's evaluations of its novice alone (docs/design.md, "Runs"): played here on ``task``, or, with
    ``workers`` > 0, handed to an :class:`EvalPool` (started by :meth:`open`, stopped by :meth:`close`).

    Args:
        cfg_dict: the run's resolved config (``RunConfig.to_dict()``), for the pool's workers.
        task: the evaluation's own task instance.
        workers: ``eval.workers`` (0: in this process).
        make_task: for the workers, a picklable callable building the task (None: the config's).
        tick: called before each action of an evaluation played here (a person's window redraws meanwhile:
            ``Attending.idle(evaluating=True)``); None: nothing.
    """

    def __init__(self, cfg_dict: dict[str, Any], task: Any, workers: int,
                 make_task: Callable[[], Any] | None = None, tick: Callable[[], None] | None = None) -> None:
        self.cfg_dict, self.task, self.workers, self.make_task = cfg_dict, task, workers, make_task
        self.tick = tick
        self.pool: EvalPool | None = None

    def open(self) -> None:
        """Start the workers (once), if the run has any."""
        if self.workers and self.pool is None:
            self.pool = EvalPool(self.cfg_dict, self.workers, self.make_task)

    def evaluate(self, learner: Any, sampler: Any, step: int, episodes: int) -> list[dict[str, Any]] | None:
        """Evaluate ``learner`` at ``step``: the rows, or None when a worker has it (then they come from
        :meth:`ready`). The rows carry the mean Q of the behaviour and novice actions on the last 1000
        transitions of ``sampler.human`` (NaN without any)."""
        recent = sampler.human.recent(1000)
        q = learner.q_values(recent) if len(recent) else (math.nan, math.nan)
        extra = {"q_behavior": q[0], "q_novice": q[1]}
        if self.pool is not None:
            self.pool.submit(step, learner.weights(), extra, episodes)
            return None
        tick = self.tick or (lambda: None)
        return evaluate_splits(self.task, lambda o: (tick(), learner.act(o, explore=False, step=0))[1], episodes,
                               step, extra)

    def ready(self, wait: bool = False) -> list[tuple[list[dict[str, Any]], bytes]]:
        """The workers' finished evaluations, in order (:meth:`EvalPool.ready`); none without workers."""
        return [] if self.pool is None else self.pool.ready(wait)

    def close(self) -> None:
        """Stop the workers, if any."""
        if self.pool is not None:
            self.pool.close()
            self.pool = None


__all__ = ["EvalPool", "Evaluator"]
