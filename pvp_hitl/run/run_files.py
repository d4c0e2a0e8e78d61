"""A run's files other than the step loop's (docs/design.md, "Runs"): its checkpoint, its resume, its
evaluations and ``best.pt``, its summary. :class:`RunFiles` is a part of
:class:`pvp_hitl.run.trainer.Trainer`, which provides the attributes it reads."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from pvp_hitl.config import RunConfig
from pvp_hitl.learners.variants import resolve_run_config
from pvp_hitl.run.checkpoint import last_good_checkpoint, restore_run_state, run_state, save_checkpoint
from pvp_hitl.run.evaluation import EVAL_KEYS, EvalLog, evaluate_splits, run_summary, truncate_eval_log
from pvp_hitl.run.weights import load_weights_file, save_weights
from runlog.manifest import EditedRunError, eval_rows_differences
from runlog.obslog import truncate_observations
from runlog.steplog import StepLogWriter, truncate_log, verify_log


class RunFiles:
    """Checkpoint, resume, evaluation and summary of a :class:`~pvp_hitl.run.trainer.Trainer`."""

    cfg: RunConfig
    counters: dict[str, Any]
    evals: list[dict[str, float]]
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
        state, path = last_good_checkpoint(out / "checkpoint.pt")
        if state is None:  # killed before its first checkpoint: start over
            for name in ("steps.csv", "eval.csv"):
                (out / name).unlink(missing_ok=True)
        else:
            normalize = lambda d: resolve_run_config(RunConfig.from_dict(d), self.variant).to_dict()  # noqa: E731
            restore_run_state(state, where=path, normalize=normalize, **self._parts())
            log = state.get("log", {})  # checkpoints of earlier versions hold no digest
            verify_log(out / "steps.csv", int(log.get("rows", c["step"])), log.get("sha256"))
            self._check_eval_log(path)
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
    def _evaluate(self, log: EvalLog) -> dict[str, float]:
        """Evaluate on the validation and the test split; a new best on validation writes ``best.pt``."""
        recent = self.sampler.human.recent(1000)
        rows, new_best = evaluate_splits(self.eval_task, self.learner, self.cfg.eval.episodes, self.counters["step"],
                                         self.evals, recent if len(recent) else None)
        for row in rows:
            log.write(row)
            if self.tb is not None:
                for k in (*EVAL_KEYS, "q_behavior", "q_novice"):
                    self.tb.scalar(f"eval_{row['split']}/{k}", row[k], row["step"])
        if new_best:
            save_weights(self.out / "best.pt", {k: v.clone() for k, v in self.learner.weights().items()})
        return rows[-1]

    def _summary(self, steps_per_second: float, elapsed: float, stopped: bool) -> dict[str, Any]:
        return run_summary(self.cfg, self.counters, self.evals, steps_per_second, elapsed, stopped)
