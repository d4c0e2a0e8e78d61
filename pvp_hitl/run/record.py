"""A run's record (docs/design.md, "Runs"): what a run counts and writes, the same for the trainer, each run of
a batched group and the SB3 and expert runs (:mod:`pvp_hitl.run.external`, which keep no checkpoints).

:class:`RunRecord` owns the counters (:class:`runlog.counters.StepCounter`, the crash-onset rule ``analysis``
applies too), ``steps.csv`` (with ``observations.bin`` and the bound monitor's log where the run keeps them),
``eval.csv`` and the evaluations, ``best.pt``, the loggers, the checkpoint and its resume, the sealed ``summary.json``.
A run calls its phases in this order:

* :meth:`open`, before the first step: on resume the files are checked against the last checkpoint and cut back
  to it, and its state is loaded into the run's :class:`RunParts`; ``config.toml``, the logs, the clocks.
* :meth:`collect` after each step, :meth:`log_terms` after each update, :meth:`evaluated` with each evaluation's
  rows, and at an episode end :meth:`end_episode`, then :meth:`checkpoint` when :meth:`checkpoint_due`.
* :meth:`close_logs` when the steps end, then :meth:`finish` (``weights.pt``, the final checkpoint, the sealed
  summary); or :meth:`abort` after a failure.
"""

from __future__ import annotations

import io
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import tomli_w
import torch

from human_models import Human
from pvp_hitl.config import RunConfig
from pvp_hitl.envs.novice_env import NoviceEnv
from pvp_hitl.learners.base import Learner
from pvp_hitl.learners.buffers import BalancedSampler
from pvp_hitl.learners.variants import Variant, resolve_run_config
from pvp_hitl.run.bound_monitor import RunMonitor
from pvp_hitl.run.checkpoint import (
    complete_interrupted_save,
    last_good_checkpoint,
    restore_run_state,
    run_state,
    save_checkpoint,
)
from pvp_hitl.run.evaluation import (
    EVAL_COLUMNS,
    EVAL_KEYS,
    EvalLog,
    check_eval_log,
    run_summary,
    select_best,
    truncate_eval_log,
)
from pvp_hitl.run.logger import make_loggers
from pvp_hitl.run.rundir import RunDirError, logged_rows
from pvp_hitl.run.verify import sealed_summary
from pvp_hitl.run.weights import load_weights_file, save_weights
from runlog.atomic import write_json, write_text
from runlog.counters import StepCounter, new_counters
from runlog.cpu import CPU_SCOPE, cpu_model, tree_cpu_time
from runlog.manifest import EditedRunError, eval_rows_differences
from runlog.obslog import ObservationLog, truncate_observations
from runlog.schema import columns
from runlog.steplog import StepLogWriter, truncate_log, verify_log


@dataclass
class RunParts:
    """What a checkpoint holds besides the record (:func:`~pvp_hitl.run.checkpoint.run_state`): the env's layout
    generator, the human's and the learner's state, the buffers."""

    env: NoviceEnv
    human: Human
    learner: Learner
    sampler: BalancedSampler


class RunRecord:
    """The counters and files of the run of ``cfg`` in ``out``.

    Args:
        cfg: the run's (resolved) configuration.
        out: the run directory.
        action_dim: the task's action size (None: discrete), for the columns of ``steps.csv``.
        parts: the run's current :class:`RunParts` (called at each checkpoint and on resume); None: the run
            neither checkpoints nor resumes.
        variant: the algorithm's variant (a resumed checkpoint's config is resolved with it).
        max_episode_steps: the task's time limit, recorded in the summary (the bound's horizon); None: not recorded.
        bound_monitor: the run's bound monitor (``run.monitor_bound``), fed every step.
        observation_space: with ``run.log_observations``, the observations' space (None: no observation log).
        loggers: TensorBoard and W&B as ``run.tensorboard`` and ``run.wandb`` say.
        group_size: the runs trained in this process (K of a batched group), recorded in the summary.
        checkpoint_every: the steps between checkpoints (None: ``run.checkpoint_every``).
    """

    allow_edited = False  # resume over an eval.csv that differs from the checkpoint's evaluations (warned)

    def __init__(self, cfg: RunConfig, out: str | Path, *, action_dim: int | None,
                 parts: Callable[[], RunParts] | None = None, variant: Variant | None = None,
                 max_episode_steps: int | None = None, bound_monitor: RunMonitor | None = None,
                 observation_space: Any = None, loggers: bool = True, group_size: int = 1,
                 checkpoint_every: int | None = None) -> None:
        self.cfg, self.out, self.action_dim, self.parts, self.variant = cfg, Path(out), action_dim, parts, variant
        self.max_episode_steps, self.bound_monitor, self.group_size = max_episode_steps, bound_monitor, group_size
        self.observation_space, self.loggers = observation_space, loggers
        self.checkpoint_every = cfg.run.checkpoint_every if checkpoint_every is None else checkpoint_every
        self.counters: dict[str, Any] = new_counters()
        self.counter = StepCounter(self.counters)
        self.evals: list[dict[str, float]] = []
        self.tb: Any = None
        self.step_log: StepLogWriter | None = None
        self.obs_log: ObservationLog | None = None
        self.eval_log: EvalLog | None = None
        self.last_checkpoint: int | None = None  # the step of the last checkpoint (None: none yet)

    # -- the phases ---------------------------------------------------------------------------------
    def open(self, resume: bool) -> None:
        """Everything before the first step: the files (checked and cut back to the checkpoint on ``resume``),
        ``config.toml``, the logs, the clocks."""
        cfg, out, c = self.cfg, self.out, self.counters
        if resume:
            self._resume_files()
        write_text(out / "config.toml", tomli_w.dumps(cfg.to_dict()))  # on resume: an extension's new step count
        if self.loggers:
            self.tb = make_loggers(out, cfg.to_dict(), tensorboard=cfg.run.tensorboard, wandb=cfg.run.wandb)
        self.step_log = StepLogWriter(out / "steps.csv", self.action_dim)
        if self.bound_monitor is not None:
            self.bound_monitor.open(resume)  # on resume: rebuilt from steps.csv
        if cfg.run.log_observations and self.observation_space is not None:
            space = self.observation_space
            self.obs_log = ObservationLog(out, space.dtype, space.shape)
        self.eval_log = EvalLog(out / "eval.csv")
        self._start_time, self._time_before = time.perf_counter(), c["wall_time"]
        self._cpu_start, self._cpu_before = tree_cpu_time(), c.get("cpu_time", 0.0)  # older checkpoints: none
        c["cpu_scope"] = CPU_SCOPE if not self._cpu_before or c.get("cpu_scope") == CPU_SCOPE else "mixed"  # cpu.py
        c["cpus"] = list(dict.fromkeys([*c.get("cpus", []), cpu_model()]))  # each segment's CPU, once
        self.last_checkpoint = c["step"] if (out / "checkpoint.pt").exists() else None
        self.counter.new_episode()
        if c.pop("mid_episode", False):  # a final checkpoint cut an episode: an extension starts the next one
            c["episode"] += 1

    def collect(self, rec: dict[str, Any], *, obs: Any = None, next_obs: Any = None, episode_end: bool) -> None:
        """One step's record ``rec``: its row of ``steps.csv`` (and the observation ``obs``, with ``next_obs`` at an
        episode end, where the run logs observations), the bound monitor, the counters."""
        c = self.counters
        self.step_log.write(rec, step=c["step"], episode=c["episode"])
        if self.bound_monitor is not None:
            self.bound_monitor.record(rec, step=c["step"], episode=c["episode"])
        if self.obs_log is not None:
            self.obs_log.write(obs)
            if episode_end:
                self.obs_log.write(next_obs)
        self.counter.step(rec, episode_end)

    def end_episode(self, success: Any) -> None:
        """The episode ended with ``success``."""
        self.counter.end_episode(success)

    def log_terms(self, terms: dict[str, torch.Tensor]) -> None:
        """An update's loss terms, for the loggers."""
        if self.tb is not None:
            self.tb.add_terms(terms)

    def evaluated(self, rows: list[dict[str, Any]], weights: Callable[[], dict[str, torch.Tensor]],
                  snapshot: bytes | None = None, *, seconds: float | None = None) -> None:
        """Append an evaluation's rows (taking ``seconds`` where it ran) to ``eval.csv``, the loggers and the counters;
        a new best on validation writes ``best.pt``: the evaluated ``snapshot`` (a ``torch.save``) or ``weights()``."""
        if seconds is not None:  # (older checkpoints have neither key)
            c = self.counters
            c["evaluations"], c["eval_wall_time"] = c.get("evaluations", 0) + 1, c.get("eval_wall_time", 0.0) + seconds
        best_before = select_best(self.evals)
        self.evals.extend(rows)
        for row in rows:
            self.eval_log.write(row)
            if self.tb is not None:
                for k in (*EVAL_KEYS, "q_behavior", "q_novice"):
                    self.tb.scalar(f"eval_{row['split']}/{k}", row[k], row["step"])
        if best_before is None or select_best(self.evals)["step"] != best_before["step"]:
            if snapshot is None:
                state = weights()
            else:
                state = torch.load(io.BytesIO(snapshot), map_location="cpu", weights_only=True)
            save_weights(self.out / "best.pt", state)

    def checkpoint_due(self) -> bool:
        """Whether this episode end is due a checkpoint: :attr:`checkpoint_every` steps since the last, not the end."""
        step = self.counters["step"]
        return self.parts is not None and step - (self.last_checkpoint or 0) >= self.checkpoint_every \
            and step < self.cfg.steps

    def checkpoint(self) -> None:
        """Save the run's state now (at an episode boundary)."""
        c = self.counters
        c["wall_time"] = self._time_before + time.perf_counter() - self._start_time
        c["cpu_time"] = self._cpu_before + tree_cpu_time() - self._cpu_start
        self._save_checkpoint()
        self.last_checkpoint = c["step"]

    def close_logs(self) -> None:
        """Close ``steps.csv``, the bound monitor's log and the observation log (their rows stay readable)."""
        if self.step_log is not None:
            self.step_log.close()
        if self.bound_monitor is not None:
            self.bound_monitor.close()
        if self.obs_log is not None:
            self.obs_log.close()

    def abort(self) -> None:
        """After a failure: close every log this record opened (what they hold stays)."""
        self.close_logs()
        if self.eval_log is not None:
            self.eval_log.close()

    def finish(self, weights: dict[str, torch.Tensor], *, stopped_by: str | None = None,
               at_boundary: bool = True) -> dict[str, Any]:
        """``weights.pt`` (the final ``weights``), the final checkpoint (``at_boundary``: the run's last step ended an
        episode) and ``summary.json`` (``stopped_by``: None, ``"human"`` or a signal's name); returns the summary."""
        out, c = self.out, self.counters
        self.eval_log.close()
        total = self._time_before + time.perf_counter() - self._start_time  # every segment of a resumed run
        c["cpu_time"] = self._cpu_before + tree_cpu_time() - self._cpu_start
        summary = self._summary(c["step"] / max(total, 1e-9), total, stopped_by)
        digest = save_weights(out / "weights.pt", weights)
        if self.parts is not None:
            c["wall_time"], c["mid_episode"] = total, not at_boundary
            self._save_checkpoint()
            c.pop("mid_episode")  # the final state: `--resume DIR --steps N` extends from it
        summary = sealed_summary(summary, out, digest)  # the digests of every file it reports on
        write_json(out / "summary.json", summary)
        if self.tb is not None:
            final = summary["final_eval"] or {}
            self.tb.hparams(self.cfg.to_dict(), {"intervention_rate": summary["intervention_rate"], **final})
            self.tb.close()
        return summary

    # -- checkpoints and resume -------------------------------------------------------------------
    def _state_parts(self) -> dict[str, Any]:
        p = self.parts()
        return {"config": self.cfg.to_dict(), "counters": self.counters, "evals": self.evals, "env": p.env,
                "human": p.human, "learner": p.learner, "sampler": p.sampler}

    def _save_checkpoint(self) -> None:
        log = self.step_log
        log.flush()
        log.check_intact()
        state = run_state(**self._state_parts())
        state["log"] = {"rows": log.rows, "sha256": log.digest()}
        if self.obs_log is not None:
            self.obs_log.flush()
            state["log"]["observations"] = self.obs_log.rows
        save_checkpoint(self.out / "checkpoint.pt", state)

    def _resume_files(self) -> None:
        out, c = self.out, self.counters
        if self.parts is None:
            raise ValueError(f"{out}: this run keeps no checkpoints; it cannot be resumed")
        complete_interrupted_save(out / "checkpoint.pt")
        state, path = last_good_checkpoint(out / "checkpoint.pt")
        if state is None:  # killed before its first checkpoint: start over, unless that would replace rows
            headers = {"steps.csv": ",".join(columns(self.action_dim)), "eval.csv": ",".join(EVAL_COLUMNS)}
            held = logged_rows(out, headers)
            if held:
                raise RunDirError(f"{out} has no checkpoint to resume from but holds rows a restart would replace "
                                  f"({', '.join(f'{name}: {n}' for name, n in held.items())}); nothing was changed: "
                                  f"start the run again into a new directory (pvp-hitl train --config "
                                  f"{out / 'config.toml'} --out NEW_DIR)")
        else:
            normalize = lambda d: resolve_run_config(RunConfig.from_dict(d, saved=True), self.variant).to_dict()  # noqa: E731
            restore_run_state(state, where=path, normalize=normalize, **self._state_parts())
            log = state.get("log", {})  # checkpoints of earlier versions hold no digest
            verify_log(out / "steps.csv", int(log.get("rows", c["step"])), log.get("sha256"))
            self._check_eval_log(path)  # names the line and column that differ (--allow-edited goes on)
            if not self.allow_edited:
                check_eval_log(out / "eval.csv", self.evals, c["step"])  # a file that is no run's
            if (out / "best.pt").exists():
                load_weights_file(out / "best.pt")  # a damaged best.pt is refused, not carried on
            if self.cfg.run.log_observations:
                truncate_observations(out, int(log.get("observations", 0)))
        if (out / "steps.csv").exists():
            truncate_log(out / "steps.csv", c["step"])
        truncate_eval_log(out / "eval.csv", c["step"], self.cfg.steps)

    def _check_eval_log(self, checkpoint: Path) -> None:
        """``eval.csv`` must hold the evaluations the checkpoint holds (later rows are cut afterwards)."""
        problems, _ = eval_rows_differences(self.out / "eval.csv", self.evals, str(checkpoint))
        if problems and not self.allow_edited:
            raise EditedRunError(f"{problems[0]}; the run cannot be resumed (--allow-edited goes on with the file "
                                 "as it is)")
        for problem in problems:
            print(f"pvp-hitl: warning: {problem} (going on: --allow-edited)", file=sys.stderr)

    def _summary(self, steps_per_second: float, elapsed: float, stopped_by: str | None) -> dict[str, Any]:
        """:func:`run_summary` with the task's time limit (``max_episode_steps``: the horizon of the bound's tests,
        which ``pvp-hitl bound`` reads) and, with ``run.monitor_bound``, the monitor's verdicts."""
        counters = {**self.counters, "group_size": self.group_size}
        summary = run_summary(self.cfg, counters, self.evals, steps_per_second, elapsed, stopped_by)
        if self.max_episode_steps is not None:
            summary["max_episode_steps"] = self.max_episode_steps
        if self.bound_monitor is not None:
            summary["bound_monitor"] = self.bound_monitor.summary()
        return summary


__all__ = ["RunParts", "RunRecord"]
