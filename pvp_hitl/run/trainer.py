"""The training loop of ``pvp-hitl train`` (docs/design.md, "The data flow of one step" and "Runs").

Each step: the novice proposes, the human decides inside :class:`NoviceEnv`, the record goes to
``steps.csv`` and the transition to the buffers, then the learner's gradient steps; evaluations on
the validation and test seeds every ``eval.every`` steps; checkpoints at episode boundaries, so a
resumed run continues exactly where the killed one was. SIGINT or SIGTERM ends the run early with a
checkpoint and its summary (docs/design.md, "Stopping a run"); so does ``run.monitor_bound = "stop"`` when the
bound's tight verdict becomes violated (:mod:`pvp_hitl.run.bound_monitor`).
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from human_models import Attending, Human, NoHuman, StopRequested, WarmStartHuman, make_demonstrator
from pvp_hitl.config import RunConfig
from pvp_hitl.envs.humans import DEVICE_KINDS, as_human, human_from_config
from pvp_hitl.envs.novice_env import NoviceEnv
from pvp_hitl.learners.buffers import BalancedSampler, buffer_factory
from pvp_hitl.learners.registry import build_learner
from pvp_hitl.learners.rounds import round_schedule
from pvp_hitl.learners.variants import resolve_run_config, variant
from pvp_hitl.run.bound_monitor import RunMonitor, stop_reason
from pvp_hitl.run.eval_pool import EvalPool
from pvp_hitl.run.evaluation import EvalLog
from pvp_hitl.run.external import EXTERNAL_ALGOS, run_external
from pvp_hitl.run.logger import make_loggers
from pvp_hitl.run.run_files import RunFiles
from pvp_hitl.run.rundir import NonFiniteLoss, directory_entries, kept_message, open_run_directory
from pvp_hitl.run.signals import interrupting, stop_now, stop_on_signals, stop_requested
from pvp_hitl.run.threads import one_thread
from pvp_hitl.run.verify import sealed_summary
from pvp_hitl.run.weights import save_weights
from pvp_hitl.tasks import Task, make_task
from pvp_hitl.validation import check_time_limit, validate_config
from runlog.atomic import write_json, write_text
from runlog.manifest import UNSEALED
from runlog.obslog import ObservationLog
from runlog.progress import progress
from runlog.steplog import StepLogWriter

TIMING_KEYS = UNSEALED  # how a run ran (timings, group size), not what it learnt
STOP_GRACE_STEPS = 200  # after a stop signal, a simulated run plays on this long for an episode end (exact resume)


class Trainer(RunFiles):
    """One run of ``cfg`` into the directory ``out``.

    Args:
        cfg: the run's configuration (not modified; :attr:`cfg` is the resolved copy the run uses).
        out: the run directory.
        task: a task instance to use instead of ``make_task(cfg.task)`` (tests, custom tasks); the
            evaluation then uses a second instance, ``type(task)()``.
        human: a human to use instead of the one ``cfg.human`` describes.
    """

    def __init__(self, cfg: RunConfig, out: str | Path, *, task: Task | None = None,
                 human: Human | None = None) -> None:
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
        self.group_size = 1  # runs trained in this process (a batched group sets K)
        self._checkpoint_every = cfg.run.checkpoint_interval(cfg.human.kind in DEVICE_KINDS)
        self.human = human
        self.bound_monitor = RunMonitor.of(cfg, self.task.max_episode_steps, self.out)  # run.monitor_bound
        self.env = NoviceEnv(self.task, human)
        self._idle = human.idle if isinstance(human, Attending) else lambda: None
        self.eval_task = make_task(cfg.task, **options) if task is None else type(task)()
        self._task_given, self.grouped = task, False  # a group's runs evaluate in-process (run/batched.py)
        self.learner = build_learner(cfg, self.variant, self.task.observation_space, self.task.action_space)
        capacity = min(cfg.learner.buffer_size, cfg.steps)
        self.sampler = BalancedSampler(
            buffer_factory(capacity, self.task.observation_space, self.task.action_space),
            balanced=self.variant.balanced, use_novice=self.variant.novice_data,
        )
        self.learner.bind(self.sampler)
        self.action_dim = None if self.task.discrete else int(np.prod(self.task.action_space.shape))
        self.counters = {"step": 0, "episode": 0, "human_steps": 0, "cost": 0.0, "crash_events": 0,
                         "successes": 0, "episodes_done": 0, "wall_time": 0.0, "cpu_time": 0.0}
        self.evals: list[dict[str, float]] = []
        self.tb = None
        self.obs_log: ObservationLog | None = None

    # -- the loop ---------------------------------------------------------------------------------
    def run(self, *, resume: bool = False) -> dict[str, Any]:
        """Train to ``cfg.steps`` (from the last checkpoint with ``resume``); returns the summary."""
        with open_run_directory(self.out, fresh=not resume), one_thread(), stop_on_signals():
            return self._run(resume)

    def _run(self, resume: bool) -> dict[str, Any]:
        self._open(resume)
        try:
            while self.counters["step"] < self.cfg.steps and self._collect():
                self._learn()
                self._after_step()
            self._end_loop()
        except BaseException:
            self._close_pool()
            raise
        finally:
            self._close_logs()
        return self._finish()

    # One step, in the parts a group of runs interleaves (pvp_hitl.run.batched): collect, learn, after.
    def _open(self, resume: bool) -> None:
        """Everything before the first step: the files (truncated to the checkpoint on ``resume``), logs, reset."""
        cfg, out, c = self.cfg, self.out, self.counters
        if resume:
            self._resume_files()
        write_text(out / "config.toml", tomli_w.dumps(cfg.to_dict()))  # on resume: an extension's new step count
        self.tb = make_loggers(out, cfg.to_dict(), tensorboard=cfg.run.tensorboard, wandb=cfg.run.wandb)
        self._log = StepLogWriter(out / "steps.csv", self.action_dim)
        if self.bound_monitor is not None:
            self.bound_monitor.open(resume)  # on resume: rebuilt from steps.csv
        if cfg.run.log_observations:
            space = self.task.observation_space
            self.obs_log = ObservationLog(out, space.dtype, space.shape)
        self._eval_log = EvalLog(out / "eval.csv")
        if cfg.eval.workers and self.eval_pool is None and not self.grouped:
            self.eval_pool = EvalPool(cfg.to_dict(), cfg.eval.workers, None if self._task_given is None else
                                      type(self._task_given))
        self._start_time, self._time_before = time.perf_counter(), c["wall_time"]
        self._cpu_start, self._cpu_before = time.process_time(), c.get("cpu_time", 0.0)  # older checkpoints: none
        self._last_ckpt = c["step"] if (out / "checkpoint.pt").exists() else None
        self._stopped: str | None = None  # "human" or the signal that stopped the run
        self._stop_seen: int | None = None  # the step at which a stop signal was first seen
        self._in_cost = False  # the previous step had cost (crash events are onsets)
        if c.pop("mid_episode", False):  # a final checkpoint cut an episode: an extension starts the next one
            c["episode"] += 1
        self._obs, _ = self.env.reset(seed=cfg.seed) if c["step"] == 0 else self.env.reset()
        self._at_boundary = True
        self._bar = progress(cfg.steps, initial=c["step"], unit="step", desc="train", enabled=cfg.run.progress)

    def _collect(self) -> bool:
        """Act, step the env with the human, log and store the transition; False if the human or a signal stopped."""
        if self._stop_here():
            return False
        c, obs = self.counters, self._obs
        action = self.learner.act(obs, explore=self.variant.explore, step=c["step"])
        try:
            with interrupting(StopRequested, when=self.cfg.human.kind in DEVICE_KINDS):  # a signal ends the wait
                next_obs, _, terminated, truncated, rec = self.env.step(action)
        except StopRequested as stop:  # Esc, the close button, a lost display or window: stop.stopped_by
            self._stopped = stop_requested() or getattr(stop, "stopped_by", "human")
            return False
        self._log.write(rec, step=c["step"], episode=c["episode"])
        if self.cfg.human.kind in DEVICE_KINDS:
            self._log.flush()  # a person's steps reach steps.csv as they are taken
        if self.bound_monitor is not None:
            self.bound_monitor.record(rec, step=c["step"], episode=c["episode"])
        if self.obs_log is not None:
            self.obs_log.write(obs)
            if terminated or truncated:
                self.obs_log.write(next_obs)
        self.sampler.add(obs=obs, next_obs=next_obs, action_novice=rec["action_novice"],
                         action_human=rec["action_human"], action=rec["action_behavior"], reward=rec["reward"],
                         done=terminated, intervene=rec["intervene"], takeover_start=rec["takeover_start"],
                         cost=rec["cost"])
        c["step"] += 1
        c["human_steps"] += rec["intervene"]
        c["cost"] += rec["cost"]
        c["crash_events"] += rec["cost"] > 0 and not self._in_cost
        self._in_cost = rec["cost"] > 0 and not (terminated or truncated)  # a new episode starts fresh
        self._obs, self._rec, self._at_boundary = next_obs, rec, terminated or truncated
        return True

    def _learn(self) -> None:
        """Up to ``updates_at(step)`` gradient steps, each on a fresh batch; then ``end_of_step``."""
        learner, n_updates = self.learner, self.learner.updates_at(self.counters["step"])
        updated = False
        for _ in range(n_updates):
            batch = self.sampler.sample(self.cfg.learner.batch_size, learner.generator)
            if batch is None:
                break
            terms = learner.update(batch)
            self._idle()  # a person's window redraws between gradient steps
            if self.tb is not None:
                self.tb.add_terms(terms)
            updated = True
        if updated:
            learner.end_of_step()

    def _after_step(self) -> None:
        """Progress, loggers, the evaluation if due and, at an episode end, counters, checkpoint and reset."""
        cfg, c, bar = self.cfg, self.counters, self._bar
        bar.update(1)
        if self.tb is not None and c["step"] % cfg.run.log_every == 0:
            self.tb.flush_terms(c["step"])
            self.tb.scalar("train/takeover_rate", c["human_steps"] / c["step"], c["step"])
        if cfg.eval.every and c["step"] % cfg.eval.every == 0 and c["step"] < cfg.steps:
            row = self._evaluate(self._eval_log)
            if row is not None:
                bar.set_postfix(takeover=f"{c['human_steps'] / c['step']:.2f}", eval_success=row["success_rate"])
        self._collect_evals(self._eval_log)
        if self._at_boundary:
            c["episode"] += 1
            c["episodes_done"] += 1
            c["successes"] += self._rec["success"]
            self._in_cost = False
            if bool(self.learner.nonfinite):
                raise NonFiniteLoss(f"a loss became NaN or infinite before step {c['step']}; "
                                    f"the run stopped; {kept_message(self._last_ckpt, self.out)}")
            if c["step"] - (self._last_ckpt or 0) >= self._checkpoint_every and c["step"] < cfg.steps:
                self._collect_evals(self._eval_log, wait=True)  # a checkpoint holds every evaluation up to it
                c["wall_time"] = self._time_before + time.perf_counter() - self._start_time
                c["cpu_time"] = self._cpu_before + time.process_time() - self._cpu_start
                self._save_checkpoint(self._log)
                self._last_ckpt = c["step"]
            if c["step"] % 50 == 0 or cfg.eval.every == 0:
                bar.set_postfix(takeover=f"{c['human_steps'] / c['step']:.2f}")
            stop = stop_requested() or stop_reason(self.bound_monitor)
            if stop is not None and c["step"] < cfg.steps:  # before the reset: an exact checkpoint
                self._stopped = stop
                return
            self._obs, _ = self.env.reset()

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

    def _end_loop(self) -> None:
        self._log.check_intact()
        if self.obs_log is not None and not self._at_boundary:  # the episode the run's end cut: its last obs
            self.obs_log.write(self._obs)

    def _close_pool(self) -> None:
        if self.eval_pool is not None:
            self.eval_pool.close()
            self.eval_pool = None

    def _close_logs(self) -> None:
        self._bar.close()
        self._log.close()
        if self.bound_monitor is not None:
            self.bound_monitor.close()
        if self.obs_log is not None:
            self.obs_log.close()

    def _finish(self) -> dict[str, Any]:
        """The final evaluation, ``weights.pt``, the final checkpoint and ``summary.json``; returns the summary."""
        cfg, out, c, learner, eval_log = self.cfg, self.out, self.counters, self.learner, self._eval_log
        if bool(learner.nonfinite):
            eval_log.close()
            raise NonFiniteLoss(f"a loss became NaN or infinite; {kept_message(self._last_ckpt, out)}")
        if not self._stopped:
            self._evaluate(eval_log)
        self._collect_evals(eval_log, wait=True)
        self._close_pool()
        eval_log.close()
        total = self._time_before + time.perf_counter() - self._start_time  # every segment of a resumed run
        c["cpu_time"] = self._cpu_before + time.process_time() - self._cpu_start
        summary = self._summary(c["step"] / max(total, 1e-9), total, self._stopped)
        digest = save_weights(out / "weights.pt", {k: v.clone() for k, v in learner.weights().items()})
        c["wall_time"], c["mid_episode"] = total, not self._at_boundary
        self._save_checkpoint(self._log)
        c.pop("mid_episode")  # the final state: `--resume DIR --steps N` extends from it
        summary = sealed_summary(summary, out, digest)  # the digests of every file it reports on
        write_json(out / "summary.json", summary)
        if self.tb is not None:
            final = summary["final_eval"] or {}
            self.tb.hparams(cfg.to_dict(), {"intervention_rate": summary["intervention_rate"], **final})
            self.tb.close()
        return summary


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
    out = Path(out)
    if not (out / "config.toml").exists():
        empty = out.is_dir() and not directory_entries(out)  # e.g. a kill before config.toml was in place
        raise ValueError(f"{out} holds no run to resume (no config.toml)" +
                         (f"; start it with pvp-hitl train ... --out {out}" if empty else ""))
    cfg = RunConfig.load(out / "config.toml", saved=True)
    try:
        validate_config(cfg)  # the run's own file: a registered task, every value's meaning
    except ValueError as err:
        raise ValueError(f"{out / 'config.toml'}: {err}") from None
    if cfg.algo in EXTERNAL_ALGOS:  # no checkpoints: run again from the start
        return run_external(cfg, out, rerun=True)
    if steps is not None and steps != cfg.steps:
        if steps < cfg.steps:
            raise ValueError(f"--steps {steps} is below the run's {cfg.steps} steps; a run cannot be shortened")
        if cfg.human.kind == "simulated" and cfg.human.params().fatigued:
            raise ValueError(f"{out / 'config.toml'}: the human's fatigue (human.kappa_end, epsilon_end, delay_end) "
                             f"ramps over the run's {cfg.steps} steps; --steps {steps} would change the ramp")
        cfg = dataclasses.replace(cfg, steps=steps)
    trainer = Trainer(cfg, out, task=task, human=human)
    trainer.allow_edited = allow_edited
    return trainer.run(resume=True)


__all__ = ["NonFiniteLoss", "TIMING_KEYS", "Trainer", "resume", "train"]
