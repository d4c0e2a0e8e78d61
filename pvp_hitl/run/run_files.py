"""A run's files other than the step loop's (docs/design.md, "Runs"): its checkpoint, its resume, its
evaluations and ``best.pt``, its summary. :class:`RunFiles` is a part of
:class:`pvp_hitl.run.trainer.Trainer`, which provides the attributes it reads."""

from __future__ import annotations

import io
import math
import sys
from pathlib import Path
from typing import Any

import torch

from pvp_hitl.config import RunConfig
from pvp_hitl.learners.variants import resolve_run_config
from pvp_hitl.run.bound_monitor import RunMonitor
from pvp_hitl.run.checkpoint import (
    complete_interrupted_save,
    last_good_checkpoint,
    restore_run_state,
    run_state,
    save_checkpoint,
)
from pvp_hitl.run.eval_pool import EvalPool
from pvp_hitl.run.evaluation import (
    EVAL_COLUMNS,
    EVAL_KEYS,
    SPLITS,
    EvalLog,
    check_eval_log,
    evaluate,
    run_summary,
    select_best,
    truncate_eval_log,
)
from pvp_hitl.run.rundir import RunDirError, logged_rows
from pvp_hitl.run.weights import load_weights_file, save_weights
from pvp_hitl.tasks import Task
from runlog.manifest import EditedRunError, eval_rows_differences
from runlog.obslog import truncate_observations
from runlog.schema import columns
from runlog.steplog import StepLogWriter, truncate_log, verify_log


class RunFiles:
    """Checkpoint, resume, evaluation and summary of a :class:`~pvp_hitl.run.trainer.Trainer`."""

    cfg: RunConfig
    task: Task
    bound_monitor: RunMonitor | None
    action_dim: int | None
    counters: dict[str, Any]
    evals: list[dict[str, float]]
    group_size: int
    allow_edited = False  # resume over an eval.csv that differs from the checkpoint's evaluations (warned)

    # -- checkpoints ------------------------------------------------------------------------------
    def _parts(self) -> dict[str, Any]:
        return {"config": self.cfg.to_dict(), "counters": self.counters, "evals": self.evals, "env": self.env,
                "human": self.human, "learner": self.learner, "sampler": self.sampler}

    def _save_checkpoint(self, log: StepLogWriter) -> None:
        log.flush()
        log.check_intact()
        state = run_state(**self._parts())
        state["log"] = {"rows": log.rows, "sha256": log.digest()}
        if self.obs_log is not None:
            self.obs_log.flush()
            state["log"]["observations"] = self.obs_log.rows
        save_checkpoint(self.out / "checkpoint.pt", state)

    def _resume_files(self) -> None:
        out, c = self.out, self.counters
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
            restore_run_state(state, where=path, normalize=normalize, **self._parts())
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

    # -- evaluation -------------------------------------------------------------------------------
    eval_pool: EvalPool | None = None

    def _evaluate(self, log: EvalLog) -> dict[str, float] | None:
        """Evaluate on the validation and the test split: here, or handed to :attr:`eval_pool` (then the rows
        arrive through :meth:`_collect_evals`); returns the test row of an evaluation made here."""
        recent = self.sampler.human.recent(1000)
        q = self.learner.q_values(recent) if len(recent) else (math.nan, math.nan)
        extra = {"q_behavior": q[0], "q_novice": q[1]}
        step, episodes = self.counters["step"], self.cfg.eval.episodes
        if self.eval_pool is not None:
            self.eval_pool.submit(step, self.learner.weights(), extra, episodes)
            return None
        policy = lambda o: self.learner.act(o, explore=False, step=0)  # noqa: E731
        rows = [{"step": step, "split": split, **evaluate(self.eval_task, policy, episodes, split), **extra}
                for split in SPLITS]
        self._record_eval(log, rows, None)
        return rows[-1]

    def _collect_evals(self, log: EvalLog, wait: bool = False) -> None:
        """Record the pool's finished evaluations in order (all of them with ``wait``)."""
        if self.eval_pool is not None:
            for rows, blob in self.eval_pool.ready(wait):
                self._record_eval(log, rows, blob)

    def _record_eval(self, log: EvalLog, rows: list[dict[str, Any]], weights: bytes | None) -> None:
        """Append an evaluation's rows to ``eval.csv`` and the loggers; a new best on validation writes
        ``best.pt`` (the evaluated ``weights``, a ``torch.save`` image; None: the learner's weights now)."""
        best_before = select_best(self.evals)
        self.evals.extend(rows)
        for row in rows:
            log.write(row)
            if self.tb is not None:
                for k in (*EVAL_KEYS, "q_behavior", "q_novice"):
                    self.tb.scalar(f"eval_{row['split']}/{k}", row[k], row["step"])
        if best_before is None or select_best(self.evals)["step"] != best_before["step"]:
            if weights is None:
                state = {k: v.clone() for k, v in self.learner.weights().items()}
            else:
                state = torch.load(io.BytesIO(weights), map_location="cpu", weights_only=True)
            save_weights(self.out / "best.pt", state)

    def _summary(self, steps_per_second: float, elapsed: float, stopped_by: str | None) -> dict[str, Any]:
        """:func:`run_summary` with the task's time limit (``max_episode_steps``: the horizon of the bound's tests,
        which ``pvp-hitl bound`` reads) and, with ``run.monitor_bound``, the monitor's verdicts."""
        counters = {**self.counters, "group_size": self.group_size}
        summary = run_summary(self.cfg, counters, self.evals, steps_per_second, elapsed, stopped_by)
        summary["max_episode_steps"] = self.task.max_episode_steps
        if self.bound_monitor is not None:
            summary["bound_monitor"] = self.bound_monitor.summary()
        return summary
