"""The batched engine: K runs of one task and algorithm in lock-step in one process (docs/design.md,
"The batched engine").

Every run is a :class:`~pvp_hitl.run.trainer.Trainer` with its own env, human, buffers, random
streams, record (step log, evaluations, checkpoints) and run directory, driven through its public phases.
Each tick steps every run's env once (``Trainer.collect``), then takes the gradient steps of all runs
together on their stacked networks (:func:`pvp_hitl.run.updates.learn` with
:mod:`pvp_hitl.learners.stacked_td3`, :mod:`~pvp_hitl.learners.stacked_dqn`), then ends every run's step
(``Trainer.after_step``: evaluation, checkpoint, reset). A group of one is the single run
itself. A run that fails leaves the group; the others continue.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from pvp_hitl.config import RunConfig
from pvp_hitl.learners.stacked_dqn import StackedDQN
from pvp_hitl.learners.stacked_td3 import StackedTD3
from pvp_hitl.learners.variants import variant
from pvp_hitl.run.rundir import extended_config, saved_config
from pvp_hitl.run.signals import stop_on_signals
from pvp_hitl.run.threads import one_thread
from pvp_hitl.run.trainer import Trainer
from pvp_hitl.run.updates import learn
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
        # one process for K runs: evaluations stay in it (eval.workers ignored), each records the process's time
        self.trainers = [Trainer(cfg, out, task=task, group=len(cfgs))
                         for cfg, out, task in zip(cfgs, outs, tasks, strict=True)]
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
        live = []
        for k, t in enumerate(self.trainers):
            try:
                t.open(self.resume[k])  # a run that cannot open has released what it took
                live.append(k)
            except Exception as err:  # noqa: BLE001
                results[k] = err
        while live:
            stepping = []
            for k in list(live):
                t = self.trainers[k]
                try:
                    if t.counters["step"] < t.cfg.steps and t.collect():
                        stepping.append(k)
                    else:
                        live.remove(k)
                        results[k] = t.finish()
                except Exception as err:  # noqa: BLE001
                    live.remove(k)
                    results[k] = self._fail(k, err)
            try:
                learn(self.trainers, stepping, self.stack.update, self.stack.end_of_step)  # stacked, in run order
            except Exception as err:  # noqa: BLE001 - the shared update failed: every run in it fails
                for k in stepping:
                    live.remove(k)
                    results[k] = self._fail(k, err)
                stepping = []
            for k in stepping:
                try:
                    self.trainers[k].after_step()
                except Exception as err:  # noqa: BLE001
                    live.remove(k)
                    results[k] = self._fail(k, err)
        return results

    def _fail(self, k: int, err: BaseException) -> BaseException:
        self.trainers[k].abort()
        return err


def train_group(cfgs: Sequence[RunConfig], outs: Sequence[str | Path], *,
                resume: bool | Sequence[bool] = False) -> list[dict[str, Any] | BaseException]:
    """Train (or resume) the runs ``cfgs`` into ``outs`` as one group; per run its summary or its error."""
    return Group(cfgs, outs, resume=resume).run()


def resume_config(out: str | Path, steps: int | None = None) -> RunConfig:
    """The configuration a resumed run continues with (``config.toml``, extended to ``steps``)."""
    return extended_config(saved_config(out), steps, out)


__all__ = ["Group", "STACKED", "resume_config", "stackable", "train_group"]
