"""The training loop of ``pvp-hitl train``: shared control, learning, evaluation, checkpoints.

Each environment step: the novice proposes, the human decides (inside :class:`NoviceEnv`), the
record goes to ``steps.csv`` and the transition to the buffers; then ``gradient_steps`` updates
(1 for TD3, 32 for DQN per appendix F). Every ``eval.every`` steps the novice is evaluated alone on
the test seeds (``eval.csv``). Checkpoints are taken at the first episode end after every
``run.checkpoint_every`` steps — at an episode boundary the whole state of a run is the learner,
the buffers, the counters and the random generators, so a resumed run continues exactly where the
killed one was: its per-step log holds every step once and its final weights equal an
uninterrupted run's.

Run directory: ``config.toml`` (resolved), ``steps.csv``, ``eval.csv``, ``summary.json``,
``checkpoint.pt``.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from tqdm import tqdm

from human_models import StopRequested
from pvp_hitl.learners.variants import resolve_learner_config, variant
from pvp_hitl.learners.buffers import BalancedSampler, buffer_factory
from pvp_hitl.run.checkpoint import load_checkpoint, save_checkpoint, write_json
from pvp_hitl.config import RunConfig
from pvp_hitl.learners.dqn import DQNLearner
from pvp_hitl.run.evaluation import EVAL_KEYS, evaluate
from pvp_hitl.learners.imitation import ImitationLearner, make_demonstrator, offline_config
from pvp_hitl.envs.novice_env import NoHuman, NoviceEnv, resolve_human
from pvp_hitl.learners.sac import SACLearner
from runlog.steplog import StepLogWriter, truncate_log
from pvp_hitl.tasks import Task, make_task
from pvp_hitl.learners.td3 import TD3Learner

EVAL_COLUMNS = ("step", *EVAL_KEYS, "q_behavior", "q_novice")
TIMING_KEYS = ("steps_per_second", "wall_time")


class NonFiniteLoss(RuntimeError):
    """A loss became NaN or infinite; the run stops and the last good checkpoint is kept."""


def _rng_state(rng: np.random.Generator) -> str:
    return json.dumps(rng.bit_generator.state)


def _set_rng_state(rng: np.random.Generator, state: str) -> None:
    rng.bit_generator.state = json.loads(state)


def build_learner(cfg: RunConfig, task: Task):
    """The learner of ``cfg.algo`` for ``task`` with the resolved hyper-parameters."""
    v = variant(cfg.algo, task.discrete)
    lcfg = resolve_learner_config(cfg.learner, v)
    if v.base == "dqn":
        return DQNLearner(task.observation_space.shape, task.action_space.n, lcfg, v, cfg.seed, cfg.steps)
    if v.base == "imitation":
        return ImitationLearner(task.observation_space.shape, task.action_space, lcfg, v, cfg.seed)
    obs_dim, act_dim = int(np.prod(task.observation_space.shape)), int(np.prod(task.action_space.shape))
    if v.base == "sac":
        return SACLearner(obs_dim, act_dim, lcfg, v, cfg.seed)
    return TD3Learner(obs_dim, act_dim, lcfg, v, cfg.seed)


class Trainer:
    """One run. ``task`` and ``human`` may be given to override what the config names (tests,
    custom tasks)."""

    def __init__(self, cfg: RunConfig, out: str | Path, *, task: Task | None = None, human: Any = None) -> None:
        if cfg.steps <= 0:
            raise ValueError(f"steps must be positive, got {cfg.steps}")
        torch.set_num_threads(1)
        self.out = Path(out)
        self.task = task or make_task(cfg.task)
        self.variant = variant(cfg.algo, self.task.discrete)
        if self.variant.offline:  # bc: N demonstration steps, then offline training (pvp_hitl/imitation.py)
            offline_config(cfg, self.variant)
        cfg.learner = resolve_learner_config(cfg.learner, self.variant)
        self.cfg = cfg
        if not self.variant.human:
            human = NoHuman()
        elif human is None:
            h = cfg.human
            if h.kind == "simulated":
                params = {"epsilon": h.epsilon, "kappa": h.kappa, "delay": h.delay,
                          "release_after": h.release_after, "profile": h.profile or None}
                human = resolve_human(params, self.task, seed=cfg.seed)
            else:
                human = resolve_human(h.kind, self.task)
        if self.variant.offline:  # bc: the human takes over at every step
            human = make_demonstrator(human, cfg.seed)
        self.human = human
        self.env = NoviceEnv(self.task, human)
        self.eval_task = make_task(cfg.task) if task is None else type(task)()
        self.learner = build_learner(cfg, self.task)
        capacity = min(cfg.learner.buffer_size, cfg.steps)
        self.sampler = BalancedSampler(
            buffer_factory(capacity, self.task.observation_space, self.task.action_space),
            balanced=self.variant.balanced, use_novice=self.variant.novice_data,
        )
        if hasattr(self.learner, "bind"):  # IWR weighs by the buffer's novice/human counts
            self.learner.bind(self.sampler)
        self.action_dim = None if self.task.discrete else int(np.prod(self.task.action_space.shape))
        self.counters = {"step": 0, "episode": 0, "human_steps": 0, "cost": 0.0, "crash_events": 0,
                         "successes": 0, "episodes_done": 0}
        self.evals: list[dict[str, float]] = []
        self.tb = None

    # -- checkpoints ------------------------------------------------------------------------------
    def _state(self) -> dict[str, Any]:
        env = self.env.get_state()
        rngs = {"env": json.dumps(env["rng"]), "learner": _rng_state(self.learner.rng)}
        if hasattr(self.human, "get_rng_state"):  # a device-driven human has no random state
            rngs["human"] = json.dumps(self.human.get_rng_state())
        return {"config": json.dumps(self.cfg.to_dict()), "counters": json.dumps(self.counters),
                "evals": json.dumps(self.evals), "rngs": rngs, "env_next_index": env["next_index"],
                "env_episode": env["episode"], "learner": self.learner.state_dict(),
                "buffers": self.sampler.state_dict()}

    def _restore(self, state: dict[str, Any]) -> None:
        if json.loads(state["config"]) != self.cfg.to_dict():
            raise ValueError(f"checkpoint in {self.out} was written by a different configuration")
        try:
            self.learner.load_state_dict(state["learner"])
            self.sampler.load_state_dict(state["buffers"])
        except (KeyError, RuntimeError) as err:
            raise ValueError(f"checkpoint in {self.out} does not match the learner: {err}") from err
        self.counters.update(json.loads(state["counters"]))
        self.evals[:] = json.loads(state["evals"])
        self.env.set_state({"rng": json.loads(state["rngs"]["env"]), "next_index": state["env_next_index"],
                            "episode": state["env_episode"]})
        _set_rng_state(self.learner.rng, state["rngs"]["learner"])
        if "human" in state["rngs"]:
            self.human.set_rng_state(json.loads(state["rngs"]["human"]))

    # -- evaluation -------------------------------------------------------------------------------
    def _evaluate(self, writer: Any) -> dict[str, float]:
        learner = self.learner
        row = {"step": self.counters["step"],
               **evaluate(self.eval_task, lambda o: learner.act(o, explore=False, step=0), self.cfg.eval.episodes)}
        recent = self.sampler.human.recent(1000)
        row["q_behavior"], row["q_novice"] = learner.q_values(recent) if len(recent) else (math.nan, math.nan)
        self.evals.append(row)
        writer.writerow([row[k] for k in EVAL_COLUMNS])
        if self.tb is not None:
            for k in EVAL_KEYS:
                self.tb.add_scalar(f"eval/{k}", row[k], row["step"])
        return row

    # -- the loop ---------------------------------------------------------------------------------
    def run(self, *, resume: bool = False) -> dict[str, Any]:
        cfg, out, c = self.cfg, self.out, self.counters
        out.mkdir(parents=True, exist_ok=True)
        if resume:
            ckpt = out / "checkpoint.pt"
            if ckpt.exists():
                self._restore(load_checkpoint(ckpt))
            else:  # killed before its first checkpoint: start over
                for name in ("steps.csv", "eval.csv"):
                    (out / name).unlink(missing_ok=True)
            truncate_log(out / "steps.csv", c["step"]) if (out / "steps.csv").exists() else None
            self._truncate_eval(c["step"])
        else:
            if (out / "steps.csv").exists() or (out / "checkpoint.pt").exists():
                raise ValueError(f"{out} already holds a run; use --resume {out} to continue it")
            cfg.save(out / "config.toml")
        if cfg.run.tensorboard:
            self.tb = _tensorboard(out)
        log = StepLogWriter(out / "steps.csv", self.action_dim)
        eval_file = open(out / "eval.csv", "a", newline="")  # noqa: SIM115 - closed below
        eval_writer = csv.writer(eval_file)
        if eval_file.tell() == 0:
            eval_writer.writerow(EVAL_COLUMNS)
            eval_file.flush()
        lcfg, learner, sampler = cfg.learner, self.learner, self.sampler
        explore = self.variant.explore
        end_of_step = getattr(learner, "end_of_step", None)  # DQN's per-step target update
        batch_size, gradient_steps, generator = lcfg.batch_size, lcfg.gradient_steps, learner.generator
        start_time, start_step = time.perf_counter(), c["step"]
        last_ckpt = c["step"]
        stopped = in_cost = False  # in_cost: the previous step of this episode had cost (crash events are onsets)
        obs, _ = self.env.reset(seed=cfg.seed) if c["step"] == 0 else self.env.reset()
        bar = tqdm(total=cfg.steps, initial=c["step"], unit="step", disable=not cfg.run.progress, dynamic_ncols=True)
        try:
            while c["step"] < cfg.steps:
                action = learner.act(obs, explore=explore, step=c["step"])
                try:
                    next_obs, _, terminated, truncated, rec = self.env.step(action)
                except StopRequested:
                    stopped = True
                    break
                log.write(rec, step=c["step"], episode=c["episode"])
                sampler.add(obs=obs, next_obs=next_obs, action_novice=rec["action_novice"],
                            action_human=rec["action_human"], action=rec["action_behavior"], reward=rec["reward"],
                            done=terminated, intervene=rec["intervene"], takeover_start=rec["takeover_start"])
                c["step"] += 1
                c["human_steps"] += rec["intervene"]
                c["cost"] += rec["cost"]
                c["crash_events"] += rec["cost"] > 0 and not in_cost
                in_cost = rec["cost"] > 0
                obs = next_obs
                if c["step"] >= lcfg.learning_starts:
                    updated = False
                    for _ in range(gradient_steps):
                        batch = sampler.sample(batch_size, generator)
                        if batch is None:
                            break
                        learner.update(batch)
                        updated = True
                    if updated and end_of_step is not None:
                        end_of_step()
                bar.update(1)
                if cfg.eval.every and c["step"] % cfg.eval.every == 0 and c["step"] < cfg.steps:
                    row = self._evaluate(eval_writer)
                    eval_file.flush()
                    bar.set_postfix(takeover=f"{c['human_steps'] / c['step']:.2f}", eval_success=row["success_rate"])
                if terminated or truncated:
                    c["episode"] += 1
                    c["episodes_done"] += 1
                    c["successes"] += rec["success"]
                    in_cost = False
                    if bool(learner.nonfinite):
                        raise NonFiniteLoss(
                            f"a loss became NaN or infinite before step {c['step']}; the run stopped and "
                            f"the last good checkpoint ({last_ckpt} steps) is kept in {out}")
                    if c["step"] - last_ckpt >= cfg.run.checkpoint_every and c["step"] < cfg.steps:
                        log.flush()
                        save_checkpoint(out / "checkpoint.pt", self._state())
                        last_ckpt = c["step"]
                    if c["step"] % 50 == 0 or cfg.eval.every == 0:
                        bar.set_postfix(takeover=f"{c['human_steps'] / c['step']:.2f}")
                    if self.tb is not None:
                        self.tb.add_scalar("train/intervention_rate", c["human_steps"] / c["step"], c["step"])
                    obs, _ = self.env.reset()
        finally:
            bar.close()
            log.close()
        if bool(learner.nonfinite):
            eval_file.close()
            raise NonFiniteLoss(f"a loss became NaN or infinite; the last good checkpoint ({last_ckpt} steps) is kept")
        if not stopped:
            self._evaluate(eval_writer)
        eval_file.close()
        elapsed = time.perf_counter() - start_time
        summary = self._summary((c["step"] - start_step) / max(elapsed, 1e-9), elapsed, stopped)
        torch.save({k: v.clone() for k, v in learner.weights().items()}, out / "weights.pt.tmp")
        (out / "weights.pt.tmp").replace(out / "weights.pt")
        write_json(out / "summary.json", summary)
        if self.tb is not None:
            self.tb.close()
        return summary

    def _truncate_eval(self, step: int) -> None:
        path = self.out / "eval.csv"
        if not path.exists():
            return
        with open(path, newline="") as f:
            rows = list(csv.reader(f)) or [list(EVAL_COLUMNS)]  # a run killed before its header was flushed
        keep = [rows[0]] + [r for r in rows[1:] if int(float(r[0])) <= step and int(float(r[0])) < self.cfg.steps]
        tmp = path.with_suffix(".csv.tmp")
        with open(tmp, "w", newline="") as f:
            csv.writer(f).writerows(keep)
        tmp.replace(path)

    def _summary(self, steps_per_second: float, elapsed: float, stopped: bool) -> dict[str, Any]:
        c = self.counters
        final = {k: self.evals[-1][k] for k in EVAL_KEYS} if self.evals else None
        best = max(self.evals, key=lambda r: (r["success_rate"], r["episodic_return"])) if self.evals else None
        return {
            "task": self.cfg.task, "algo": self.cfg.algo, "seed": self.cfg.seed,
            "total_steps": c["step"], "human_steps": int(c["human_steps"]),
            "intervention_rate": c["human_steps"] / max(c["step"], 1),
            "total_safety_cost": float(c["cost"]), "crash_events": int(c["crash_events"]),
            "episodes": c["episodes_done"],
            "train_success_rate": c["successes"] / max(c["episodes_done"], 1),
            "final_eval": final, "best_eval": {k: best[k] for k in ("step", *EVAL_KEYS)} if best else None,
            "stopped_by_human": stopped, "steps_per_second": steps_per_second, "wall_time": elapsed,
        }


def _tensorboard(out: Path):
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError as err:
        raise RuntimeError("--tensorboard needs the tensorboard extra: pip install 'pvp-hitl[tensorboard]'") from err
    return SummaryWriter(str(out / "tb"))


def train(cfg: RunConfig, out: str | Path, *, task: Task | None = None, human: Any = None) -> dict[str, Any]:
    """Run ``cfg`` into the directory ``out``; returns the summary."""
    return Trainer(cfg, out, task=task, human=human).run()


def resume(out: str | Path, *, task: Task | None = None, human: Any = None) -> dict[str, Any]:
    """Continue the run in ``out`` from its last checkpoint."""
    out = Path(out)
    if not (out / "config.toml").exists():
        raise ValueError(f"{out} holds no run to resume (no config.toml)")
    return Trainer(RunConfig.load(out / "config.toml"), out, task=task, human=human).run(resume=True)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="pvp-hitl train", description="Train a learner with a human in the loop.")
    p.add_argument("--task")
    p.add_argument("--algo")
    p.add_argument("--steps", type=int)
    p.add_argument("--seed", type=int)
    p.add_argument("--out", help="run directory")
    p.add_argument("--config", help="a TOML file with a RunConfig; flags override it")
    p.add_argument("--resume", metavar="DIR", help="continue the run in DIR")
    p.add_argument("--human", choices=["simulated", "keyboard", "gamepad"])
    p.add_argument("--epsilon", type=float)
    p.add_argument("--kappa", type=float)
    p.add_argument("--delay", type=int)
    p.add_argument("--release-after", type=int)
    p.add_argument("--profile", choices=["keyboard", "gamepad", "wheel"])
    p.add_argument("--eval-every", type=int)
    p.add_argument("--eval-episodes", type=int)
    p.add_argument("--tensorboard", action="store_true", default=None)
    p.add_argument("--no-progress", action="store_true")
    return p


def config_from_args(args: argparse.Namespace) -> RunConfig:
    data = RunConfig.load(args.config).to_dict() if args.config else RunConfig().to_dict()
    for key, dotted in [("task", "task"), ("algo", "algo"), ("steps", "steps"), ("seed", "seed"),
                        ("human", "human.kind"), ("epsilon", "human.epsilon"), ("kappa", "human.kappa"),
                        ("delay", "human.delay"), ("release_after", "human.release_after"),
                        ("profile", "human.profile"), ("eval_every", "eval.every"),
                        ("eval_episodes", "eval.episodes"), ("tensorboard", "run.tensorboard")]:
        value = getattr(args, key)
        if value is not None:
            *parents, leaf = dotted.split(".")
            d = data
            for part in parents:
                d = d.setdefault(part, {})
            d[leaf] = value
    if args.no_progress:
        data.setdefault("run", {})["progress"] = False
    return RunConfig.from_dict(data)


def main(argv: list[str]) -> int:
    p = _parser()
    args = p.parse_args(argv)
    try:
        if args.resume:
            summary = resume(args.resume)
        else:
            if not args.out:
                p.error("--out DIR is required (or --resume DIR)")
            cfg = config_from_args(args)
            if cfg.steps <= 0:
                p.error(f"--steps must be positive, got {cfg.steps}")
            variant(cfg.algo, make_task(cfg.task).discrete)  # fail on a bad algo/task before any work
            summary = train(cfg, args.out)
    except (ValueError, NonFiniteLoss) as err:
        print(f"pvp-hitl train: error: {err}")
        return 1
    print(json.dumps({k: v for k, v in summary.items()}, indent=2))
    return 0


__all__ = ["NonFiniteLoss", "Trainer", "gym", "main", "resume", "train"]
