"""The batched engine: K runs of one task and algorithm in lock-step in one process (docs/design.md,
"The batched engine").

Every run is a :class:`~pvp_hitl.run.trainer.Trainer` with its own env, human, buffers, random
streams, step log, evaluations, checkpoints and run directory. Each tick steps every run's env once
(the single run's ``_collect``), then takes the gradient steps of all runs together on their stacked
networks (:mod:`pvp_hitl.learners.stacked_td3`, :mod:`~pvp_hitl.learners.stacked_dqn`), then ends
every run's step (``_after_step``: evaluation, checkpoint, reset). A group of one is the single run
itself. A run that fails leaves the group; the others continue.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from contextlib import ExitStack
from pathlib import Path
from typing import Any

from pvp_hitl.config import RunConfig
from pvp_hitl.learners.stacked_dqn import StackedDQN
from pvp_hitl.learners.stacked_td3 import StackedTD3
from pvp_hitl.learners.variants import variant
from pvp_hitl.run.rundir import open_run_directory
from pvp_hitl.run.signals import stop_on_signals
from pvp_hitl.run.threads import one_thread
from pvp_hitl.run.trainer import Trainer
from pvp_hitl.tasks import Task

STACKED = {"td3": StackedTD3, "dqn": StackedDQN}  # the bases a group can stack; others run one per process


def stackable(algo: str, discrete: bool) -> bool:
    """Whether runs of ``algo`` can share a group (a TD3- or DQN-based algorithm)."""
    return variant(algo, discrete).base in STACKED


class Group:
    """K runs trained together.

    Args:
        cfgs: the runs' configurations (one task and algorithm; equal learner settings and spaces).
        outs: their run directories.
        resume: per run (or for all), continue from the run's last checkpoint as ``pvp-hitl train --resume``.
        tasks: per run, a task instance instead of ``cfg.task``'s (tests, custom tasks), as for :class:`Trainer`.
    """

    def __init__(self, cfgs: Sequence[RunConfig], outs: Sequence[str | Path], *,
                 resume: bool | Sequence[bool] = False, tasks: Sequence[Task | None] | None = None) -> None:
        if len(cfgs) != len(outs) or not cfgs:
            raise ValueError("a group needs one run directory per configuration, and at least one run")
        self.resume = [resume] * len(cfgs) if isinstance(resume, bool) else list(resume)
        tasks = list(tasks) if tasks is not None else [None] * len(cfgs)
        self.trainers = [Trainer(cfg, out, task=task) for cfg, out, task in zip(cfgs, outs, tasks, strict=True)]
        for trainer in self.trainers:
            trainer.grouped = True  # one process for K runs: evaluations stay in it (eval.workers ignored)
            trainer.group_size = len(self.trainers)  # each records the process's time: summary "group_size"
        first = self.trainers[0]
        for t in self.trainers[1:]:
            if (t.cfg.task, t.cfg.algo) != (first.cfg.task, first.cfg.algo) or \
                    t.task.observation_space.shape != first.task.observation_space.shape or \
                    t.task.action_space != first.task.action_space:
                raise ValueError(f"a group's runs share task and algorithm: {t.cfg.task}/{t.cfg.algo} is not "
                                 f"{first.cfg.task}/{first.cfg.algo} (or its spaces differ)")
        self.stack = None
        if len(self.trainers) > 1:
            base = first.variant.base
            if base not in STACKED:
                raise ValueError(f"algo {first.cfg.algo!r} ({base}) cannot be batched; run it one per process")
            self.stack = STACKED[base]([t.learner for t in self.trainers])
            for t, view in zip(self.trainers, self.stack.views, strict=True):
                t.learner = view

    @one_thread()
    @stop_on_signals()
    def run(self) -> list[dict[str, Any] | BaseException]:
        """Train every run to its ``steps``; per run, its summary or the exception that stopped it. A stop
        signal ends every run as it ends a single run, each with its checkpoint and summary."""
        if self.stack is None:
            try:
                return [self.trainers[0].run(resume=self.resume[0])]
            except Exception as err:  # noqa: BLE001 - reported per run, as in a group
                return [err]
        results: list[Any] = [None] * len(self.trainers)
        locks = [ExitStack() for _ in self.trainers]
        live = []
        for k, t in enumerate(self.trainers):
            try:
                locks[k].enter_context(open_run_directory(t.out, fresh=not self.resume[k]))
                t._open(self.resume[k])
                live.append(k)
            except Exception as err:  # noqa: BLE001
                results[k] = self._fail(k, err, locks)
        while live:
            stepping = []
            for k in list(live):
                t = self.trainers[k]
                try:
                    if t.counters["step"] < t.cfg.steps and t._collect():
                        stepping.append(k)
                    else:
                        live.remove(k)
                        results[k] = self._finish(k, locks)
                except Exception as err:  # noqa: BLE001
                    live.remove(k)
                    results[k] = self._fail(k, err, locks)
            try:
                self._learn(stepping)
            except Exception as err:  # noqa: BLE001 - the shared update failed: every run in it fails
                for k in stepping:
                    live.remove(k)
                    results[k] = self._fail(k, err, locks)
                stepping = []
            for k in stepping:
                try:
                    self.trainers[k]._after_step()
                except Exception as err:  # noqa: BLE001
                    live.remove(k)
                    results[k] = self._fail(k, err, locks)
        return results

    def _learn(self, stepping: list[int]) -> None:
        """The gradient steps of every stepping run at this tick, stacked; each run samples its own batch
        with its own generator, in the order of the single run (sample, update, sample, ...)."""
        todo = {k: self.trainers[k].learner.updates_at(self.trainers[k].counters["step"]) for k in stepping}
        todo = {k: n for k, n in todo.items() if n > 0}
        updated, done = set(), 0
        while todo:
            batches: list[Any] = [None] * len(self.trainers)
            for k in list(todo):
                t = self.trainers[k]
                batches[k] = t.sampler.sample(t.cfg.learner.batch_size, t.learner.generator)
                if batches[k] is None:  # this run's buffers are too small yet: no more updates at this step
                    del todo[k]
            if not any(b is not None for b in batches):
                break
            for k, terms in enumerate(self.stack.update(batches)):
                if terms is not None:
                    updated.add(k)
                    if self.trainers[k].tb is not None:
                        self.trainers[k].tb.add_terms(terms)
            done += 1
            todo = {k: n for k, n in todo.items() if n > done}
        self.stack.end_of_step(sorted(updated))

    def _finish(self, k: int, locks: list[ExitStack]) -> dict[str, Any]:
        t = self.trainers[k]
        try:
            try:
                t._end_loop()
            finally:
                t._close_logs()
            return t._finish()
        finally:
            locks[k].close()

    def _fail(self, k: int, err: BaseException, locks: list[ExitStack]) -> BaseException:
        t = self.trainers[k]
        try:
            if getattr(t, "_bar", None) is not None:
                t._close_logs()
        except Exception:  # noqa: BLE001, S110 - the run already failed; its error is the one to report
            pass
        locks[k].close()
        return err


def train_group(cfgs: Sequence[RunConfig], outs: Sequence[str | Path], *,
                resume: bool | Sequence[bool] = False) -> list[dict[str, Any] | BaseException]:
    """Train (or resume) the runs ``cfgs`` into ``outs`` as one group; per run its summary or its error."""
    return Group(cfgs, outs, resume=resume).run()


def resume_config(out: str | Path, steps: int | None = None) -> RunConfig:
    """The configuration a resumed run continues with (``config.toml``, extended to ``steps``)."""
    cfg = RunConfig.load(Path(out) / "config.toml", saved=True)
    return cfg if steps is None else dataclasses.replace(cfg, steps=max(steps, cfg.steps))


__all__ = ["Group", "STACKED", "resume_config", "stackable", "train_group"]
