"""The training loop of ``pvp-hitl train`` (docs/design.md, "The data flow of one step" and "Runs").

Each step: the novice proposes, the human decides inside :class:`NoviceEnv`, the record goes to
``steps.csv`` and the transition to the buffers, then the learner's gradient steps; evaluations on
the validation and test seeds every ``eval.every`` steps; checkpoints at episode boundaries, so a
resumed run continues exactly where the killed one was. SIGINT or SIGTERM ends the run early with a
checkpoint and its summary (docs/design.md, "Stopping a run"); so does ``run.monitor_bound = "stop"`` when the
bound's tight verdict becomes violated (:mod:`pvp_hitl.run.bound_monitor`).
"""

from __future__ import annotations

import weakref
from contextlib import ExitStack
from pathlib import Path
from typing import Any

import numpy as np

from human_models import Attending, Human, Interruptible, NoHuman, StopRequested, WarmStartHuman, make_demonstrator
from pvp_hitl.config import RunConfig
from pvp_hitl.envs.humans import DEVICE_KINDS, as_human, human_from_config
from pvp_hitl.envs.novice_env import NoviceEnv
from pvp_hitl.learners.buffers import BalancedSampler, buffer_factory
from pvp_hitl.learners.registry import build_learner
from pvp_hitl.learners.rounds import round_schedule
from pvp_hitl.learners.variants import resolve_run_config, variant
from pvp_hitl.run.bound_monitor import RunMonitor, stop_reason
from pvp_hitl.run.eval_pool import Evaluator
from pvp_hitl.run.external import EXTERNAL_ALGOS, run_external
from pvp_hitl.run.record import RunParts, RunRecord
from pvp_hitl.run.rundir import NonFiniteLoss, extended_config, kept_message, open_run_directory, saved_config
from pvp_hitl.run.signals import interrupting, stop_now, stop_on_signals, stop_requested
from pvp_hitl.run.threads import one_thread
from pvp_hitl.run.updates import learn
from pvp_hitl.tasks import Task, make_task
from pvp_hitl.validation import check_time_limit, validate_config
from runlog.manifest import UNSEALED
from runlog.progress import progress

TIMING_KEYS = UNSEALED  # how a run ran (timings, group size), not what it learnt
STOP_GRACE_STEPS = 200  # after a stop signal, a simulated run plays on this long for an episode end (exact resume)


class Trainer:
    """One run of ``cfg`` into the directory ``out``.

    Args:
        cfg: the run's configuration (not modified; :attr:`cfg` is the resolved copy the run uses).
        out: the run directory.
        task: a task instance to use instead of ``make_task(cfg.task)`` (tests, custom tasks); the
            evaluation then uses a second instance, ``type(task)()``.
        human: a human to use instead of the one ``cfg.human`` describes.
        group: K for a run of a batched group of K (:mod:`pvp_hitl.run.batched`): it evaluates in this process
            and records ``group_size`` K; None: a run on its own.

    Its phases, public so that a batched group interleaves K runs (docs/design.md, "The batched engine"):
    :meth:`open`, then per step :meth:`collect` (False: stop), :meth:`learn` (a group learns stacked instead)
    and :meth:`after_step`, then :meth:`finish`, or :meth:`abort` after a failure. :meth:`run` calls them in order.
    """

    def __init__(self, cfg: RunConfig, out: str | Path, *, task: Task | None = None,
                 human: Human | None = None, group: int | None = None) -> None:
        validate_config(cfg)
        self.out = Path(out)
        device = cfg.human.kind in DEVICE_KINDS  # a real person must see the task: it renders frames
        options = cfg.task_options or {}
        self.task = task or make_task(cfg.task, render_mode="rgb_array" if device else None, **options)
        check_time_limit(cfg, self.task.max_episode_steps, cfg.task)  # also for a task that knows it only when built
        self.variant = variant(cfg.algo, self.task.discrete)
        self.cfg = cfg = resolve_run_config(cfg, self.variant)
        if not self.variant.human:
            human = NoHuman()
        elif human is None:
            human = human_from_config(cfg.human, self.task, cfg.seed, horizon=cfg.steps)
        else:
            human = as_human(human)
        if self.variant.offline:  # bc: the human takes over at every step
            human = make_demonstrator(human, cfg.seed)
        elif self.variant.rounds:  # HG-DAgger, IWR: the BC warm start's demonstrations first
            human = WarmStartHuman(human, make_demonstrator(human, cfg.seed),
                                   round_schedule(cfg.learner, cfg.steps)[0])
        self.human = human
        self.env = NoviceEnv(self.task, human)
        self._idle = human.idle if isinstance(human, Attending) else lambda: None
        self._tell_stop = human.request_stop if isinstance(human, Interruptible) else None
        self.eval_task = make_task(cfg.task, **options) if task is None else type(task)()
        workers = 0 if group is not None else cfg.eval.workers  # a group's runs evaluate in-process
        self.evaluator = Evaluator(cfg.to_dict(), self.eval_task, workers, None if task is None else type(task),
                                   tick=(lambda: human.idle(evaluating=True)) if self._tell_stop else None)
        self.learner = build_learner(cfg, self.variant, self.task.observation_space, self.task.action_space)
        capacity = min(cfg.learner.buffer_size, cfg.steps)
        self.sampler = BalancedSampler(
            buffer_factory(capacity, self.task.observation_space, self.task.action_space),
            balanced=self.variant.balanced, use_novice=self.variant.novice_data,
        )
        self.learner.bind(self.sampler)
        action_dim = None if self.task.discrete else int(np.prod(self.task.action_space.shape))
        me = weakref.ref(self)  # no reference cycle: a trainer nobody holds is freed at once, and its tasks with it
        self.record = RunRecord(cfg, self.out, action_dim=action_dim, parts=lambda: me().parts(), variant=self.variant,
                                max_episode_steps=self.task.max_episode_steps,
                                bound_monitor=RunMonitor.of(cfg, self.task.max_episode_steps, self.out),
                                observation_space=self.task.observation_space, group_size=group or 1,
                                checkpoint_every=cfg.run.checkpoint_interval(cfg.human.kind in DEVICE_KINDS))
        self._lock: ExitStack | None = None  # the run directory's, from open() to finish() or abort()
        self._bar: Any = None

    @property
    def counters(self) -> dict[str, Any]:
        """The run's counters (:attr:`record`'s)."""
        return self.record.counters

    def parts(self) -> RunParts:
        """What a checkpoint holds of this run besides its record (the learner may be a group's view)."""
        return RunParts(self.env, self.human, self.learner, self.sampler)

    # -- the loop ---------------------------------------------------------------------------------
    def run(self, *, resume: bool = False) -> dict[str, Any]:
        """Train to ``cfg.steps`` (from the last checkpoint with ``resume``); returns the summary."""
        with one_thread(), stop_on_signals():
            self.open(resume)
            try:
                while self.counters["step"] < self.cfg.steps and self.collect():
                    self.learn()
                    self.after_step()
            except BaseException:
                self.abort()
                raise
            return self.finish()

    def open(self, resume: bool = False) -> None:
        """Everything before the first step: the run directory's lock, the record (its files cut back to the
        checkpoint on ``resume``), the evaluation workers, the first reset."""
        self._lock = ExitStack()
        self._lock.enter_context(open_run_directory(self.out, fresh=not resume))
        try:
            cfg, c = self.cfg, self.counters
            self.record.open(resume)
            self.evaluator.open()
            self._stopped: str | None = None  # "human" or the signal that stopped the run
            self._stop_seen: int | None = None  # the step at which a stop signal was first seen
            self._obs, _ = self.env.reset(seed=cfg.seed) if c["step"] == 0 else self.env.reset()
            self._at_boundary = True
            self._bar = progress(cfg.steps, initial=c["step"], unit="step", desc="train", enabled=cfg.run.progress)
        except BaseException:
            self.abort()
            raise

    def collect(self) -> bool:
        """Act, step the env with the human, record and store the transition; False if the human or a signal
        stopped the run."""
        if self._stop_here():
            return False
        c, obs = self.counters, self._obs
        action = self.learner.act(obs, explore=self.variant.explore, step=c["step"])
        try:
            with interrupting(StopRequested, when=self.cfg.human.kind in DEVICE_KINDS, tell=self._tell_stop):
                next_obs, _, terminated, truncated, rec = self.env.step(action)
        except StopRequested as stop:  # Esc, the close button, a lost display or window: stop.stopped_by
            self._stopped = stop_requested() or stop.stopped_by
            return False
        self.record.collect(rec, obs=obs, next_obs=next_obs, episode_end=terminated or truncated)
        if self.cfg.human.kind in DEVICE_KINDS:
            self.record.step_log.flush()  # a person's steps reach steps.csv as they are taken
        self.sampler.add(obs=obs, next_obs=next_obs, action_novice=rec["action_novice"],
                         action_human=rec["action_human"], action=rec["action_behavior"], reward=rec["reward"],
                         done=terminated, intervene=rec["intervene"], takeover_start=rec["takeover_start"],
                         cost=rec["cost"])
        self._obs, self._rec, self._at_boundary = next_obs, rec, terminated or truncated
        return True

    def learn(self) -> None:
        """This step's gradient steps (:func:`pvp_hitl.run.updates.learn`)."""
        learner = self.learner
        learn([self], [0], lambda batches: [self._update(batches[0])],
              lambda runs: learner.end_of_step() if runs else None)

    def _update(self, batch: Any) -> dict[str, float]:
        """One gradient step; a person's window redraws after it (``Attending.idle``)."""
        terms = self.learner.update(batch)
        self._idle()
        return terms

    def after_step(self) -> None:
        """Progress, loggers, the evaluation if due and, at an episode end, counters, checkpoint and reset."""
        cfg, c, bar, tb = self.cfg, self.counters, self._bar, self.record.tb
        bar.update(1)
        if tb is not None and c["step"] % cfg.run.log_every == 0:
            tb.flush_terms(c["step"])
            tb.scalar("train/takeover_rate", c["human_steps"] / c["step"], c["step"])
        if cfg.eval.every and c["step"] % cfg.eval.every == 0 and c["step"] < cfg.steps:
            row = self._evaluate()
            if row is not None:
                bar.set_postfix(takeover=f"{c['human_steps'] / c['step']:.2f}", eval_success=row["success_rate"])
        self._collect_evals()
        if self._at_boundary:
            self.record.end_episode(self._rec["success"])
            if bool(self.learner.nonfinite):
                raise NonFiniteLoss(f"a loss became NaN or infinite before step {c['step']}; "
                                    f"the run stopped; {kept_message(self.record.last_checkpoint, self.out)}")
            if self.record.checkpoint_due():
                self._collect_evals(wait=True)  # a checkpoint holds every evaluation up to it
                self.record.checkpoint()
            if c["step"] % 50 == 0 or cfg.eval.every == 0:
                bar.set_postfix(takeover=f"{c['human_steps'] / c['step']:.2f}")
            stop = stop_requested() or stop_reason(self.record.bound_monitor)
            if stop is not None and c["step"] < cfg.steps:  # before the reset: an exact checkpoint
                self._stopped = stop
                return
            self._obs, _ = self.env.reset()

    def finish(self) -> dict[str, Any]:
        """The end of the steps: the final evaluation, ``weights.pt``, the final checkpoint and ``summary.json``;
        returns the summary. The lock is released, also when it raises."""
        try:
            try:
                self.record.step_log.check_intact()
                if self.record.obs_log is not None and not self._at_boundary:  # the episode the end cut: its last obs
                    self.record.obs_log.write(self._obs)
            finally:
                self._bar.close()
                self.record.close_logs()
            if bool(self.learner.nonfinite):
                self.record.eval_log.close()
                raise NonFiniteLoss(f"a loss became NaN or infinite; "
                                    f"{kept_message(self.record.last_checkpoint, self.out)}")
            if not self._stopped:
                self._evaluate()
            self._collect_evals(wait=True)
            self.evaluator.close()
            return self.record.finish(self._weights(), stopped_by=self._stopped, at_boundary=self._at_boundary)
        except BaseException:
            self.evaluator.close()
            raise
        finally:
            self._release()

    def abort(self) -> None:
        """After a failure: stop the evaluation workers, close the logs, release the lock (as far as they were
        opened; errors closing them are not raised over the failure's)."""
        try:
            self.evaluator.close()
            if self._bar is not None:
                self._bar.close()
            self.record.abort()
        except Exception:  # noqa: BLE001, S110 - the run already failed; its error is the one to report
            pass
        finally:
            self._release()

    def _release(self) -> None:
        if self._lock is not None:
            self._lock.close()
            self._lock = None

    def _stop_here(self) -> bool:
        """Whether a stop signal ends the run before the next step: at once with a person at the controls or
        after a second signal, else once :data:`STOP_GRACE_STEPS` passed without an episode end."""
        name = stop_requested()
        if self._stopped is None and name is not None:
            self._stop_seen = self.counters["step"] if self._stop_seen is None else self._stop_seen
            if stop_now() or self.cfg.human.kind in DEVICE_KINDS or \
                    self.counters["step"] - self._stop_seen >= STOP_GRACE_STEPS:
                self._stopped = name  # mid-episode: the resumed run abandons this episode
        return self._stopped is not None

    # -- evaluation -------------------------------------------------------------------------------
    def _weights(self) -> dict[str, Any]:
        return {k: v.clone() for k, v in self.learner.weights().items()}  # out of a group's stack

    def _evaluate(self) -> dict[str, float] | None:
        """Evaluate now (or hand it to a worker); the test row of an evaluation made here."""
        rows = self.evaluator.evaluate(self.learner, self.sampler, self.counters["step"], self.cfg.eval.episodes)
        if rows is None:
            return None
        self.record.evaluated(rows, self._weights)
        return rows[-1]

    def _collect_evals(self, wait: bool = False) -> None:
        """Record the workers' finished evaluations in order (all of them with ``wait``)."""
        for rows, snapshot in self.evaluator.ready(wait):
            self.record.evaluated(rows, self._weights, snapshot)


def train(cfg: RunConfig, out: str | Path, *, task: Task | None = None, human: Human | None = None) -> dict[str, Any]:
    """Run ``cfg`` into the directory ``out``; returns the summary. SB3's sac and ppo and the expert alone
    run in :mod:`pvp_hitl.run.external` (same run directory)."""
    validate_config(cfg)  # a clear error for e.g. sac on a discrete task, before anything is written
    if cfg.algo in EXTERNAL_ALGOS:
        return run_external(cfg, out)
    return Trainer(cfg, out, task=task, human=human).run()


def resume(out: str | Path, *, steps: int | None = None, task: Task | None = None,
           human: Human | None = None, allow_edited: bool = False) -> dict[str, Any]:
    """Continue the run in ``out`` from its last checkpoint; with ``steps``, to that many steps in all.

    An extension continues from the final checkpoint (learner, buffers, counters, random streams) and
    abandons the unfinished last episode. It is not a run made to ``steps`` from the start wherever the
    config depends on the total: buffer capacity ``min(buffer_size, steps)``, DQN's ε schedule, rounds.
    An ``eval.csv`` that differs from the checkpoint's evaluations is refused unless ``allow_edited``.
    """
    cfg = saved_config(out)
    if cfg.algo in EXTERNAL_ALGOS:  # no checkpoints: run again from the start
        return run_external(cfg, out, rerun=True)
    cfg = extended_config(cfg, steps, out)
    trainer = Trainer(cfg, out, task=task, human=human)
    trainer.record.allow_edited = allow_edited
    return trainer.run(resume=True)


__all__ = ["NonFiniteLoss", "TIMING_KEYS", "Trainer", "resume", "train"]
