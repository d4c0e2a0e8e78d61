"""Runs of policies that our training loop does not train: Stable-Baselines3's SAC and PPO (Table 1's
RL rows, ``--algo sac|ppo``, the optional ``baselines`` extra) and the task's expert alone (Table 1's
"Human Demo." row, ``--algo expert``). Each writes an ordinary run directory: ``config.toml``,
``steps.csv``, ``eval.csv`` (validation and test rows), ``summary.json``, ``weights.pt`` and ``best.pt``;
an SB3 run also ``model.zip``, SB3's own save of the trained model (``PPO.load`` reads it; so do
``load_policy`` and ``pvp-hitl eval``, :mod:`pvp_hitl.run.sb3_policy`).

Why a separate runner and not the Learner protocol: SB3's algorithms own their collection loop
(PPO's on-policy rollouts, SAC's replay and update schedule); wrapping them step by step behind
``act``/``update`` would re-implement that loop. Here SB3 runs its own ``learn`` on a gymnasium view
of the task with the task reward and no human (:class:`_TaskRewardEnv`, which logs every step to
``steps.csv`` exactly as the trainer does), and a callback evaluates the deterministic policy every
``eval.every`` steps with the trainer's evaluation (validation and test, ``best.pt`` on a new best
validation score). Hyper-parameters are SB3's defaults (its SAC and PPO follow the original papers),
with γ = ``learner.gamma`` and PPO's rollout length capped at the run's ``steps`` so that a short run
updates at least once. These runs do not checkpoint: ``resume`` runs them again from the start
(deterministic on CPU for a given seed).

The expert run lets the task's expert drive ``steps`` training steps through the configured
simulated human as demonstrator (the human data of Table 1's row: its training cost and success),
then evaluates the expert alone (no ε) on the validation and test seeds; ``weights.pt`` is empty.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from human_models import NoHuman, make_demonstrator
from pvp_hitl.config import RunConfig
from pvp_hitl.envs.humans import human_from_config
from pvp_hitl.envs.novice_env import NoviceEnv
from pvp_hitl.run.assembly import action_dim, config_task
from pvp_hitl.run.evaluation import evaluate_splits
from pvp_hitl.run.record import RunRecord
from pvp_hitl.run.sb3_policy import MODEL, sb3_class
from pvp_hitl.run.threads import one_thread
from pvp_hitl.tasks import Task

SB3_ALGOS = ("sac", "ppo")
EXTERNAL_ALGOS = (*SB3_ALGOS, "expert")


def _record(cfg: RunConfig, out: Path, task: Task) -> RunRecord:
    """The run's record (:class:`~pvp_hitl.run.record.RunRecord`, without checkpoints), opened: a rerun starts over."""
    for name in ("steps.csv", "eval.csv", "best.pt", "summary.json"):
        (out / name).unlink(missing_ok=True)
    record = RunRecord(cfg, out, action_dim=action_dim(task),
                       loggers=False)
    record.open(resume=False)
    return record


def _collect(record: RunRecord, rec: dict, terminated: bool, truncated: bool) -> None:
    """One step of ``rec``, and the end of its episode if it ended one."""
    record.collect(rec, episode_end=terminated or truncated)
    if terminated or truncated:
        record.end_episode(rec["success"])


def _evaluate(record: RunRecord, task: Task, policy: Any, weights: Any) -> None:
    """Both splits at the current step; ``best.pt`` = ``weights()`` on a new best validation score."""
    nan, start = {"q_behavior": float("nan"), "q_novice": float("nan")}, time.perf_counter()
    rows = evaluate_splits(task, policy, record.cfg.eval.episodes, record.counters["step"], nan)
    record.evaluated(rows, weights, seconds=time.perf_counter() - start)


class _TaskRewardEnv(gym.Env):
    """The task for an RL baseline: no human, the task reward, every step logged by ``run``."""

    def __init__(self, task: Task, record: RunRecord) -> None:
        self.env, self.record = NoviceEnv(task, NoHuman()), record
        self.observation_space, self.action_space = task.observation_space, task.action_space
        self.discrete = task.discrete

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[Any, dict]:
        return self.env.reset(seed=seed)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
        action = int(np.asarray(action).reshape(-1)[0]) if self.discrete else np.asarray(action, dtype=np.float32)
        obs, _, terminated, truncated, rec = self.env.step(action)
        _collect(self.record, rec, terminated, truncated)
        return obs, float(rec["reward"]), terminated, truncated, {}


def _sb3_weights(model: Any) -> dict[str, torch.Tensor]:
    return {k: v.detach().clone() for k, v in model.policy.state_dict().items()}


def run_sb3(cfg: RunConfig, out: Path) -> dict[str, Any]:
    """Train SB3's ``cfg.algo`` (sac or ppo) on the task reward into ``out``."""
    cls = sb3_class(cfg.algo)  # ValueError naming the extra when SB3 is missing
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.logger import Logger
    task, eval_task = config_task(cfg), config_task(cfg)
    record = _record(cfg, out, task)
    env = _TaskRewardEnv(task, record)
    kwargs: dict[str, Any] = {"gamma": cfg.learner.gamma, "seed": cfg.seed, "device": "cpu", "verbose": 0}
    if cfg.algo == "ppo":
        kwargs["n_steps"] = min(2048, cfg.steps)
    model = cls("MlpPolicy", env, **kwargs)
    model.set_logger(Logger(folder=None, output_formats=[]))  # our record logs; SB3's default makes /tmp/SB3-*

    def policy(obs: Any) -> Any:
        action = model.predict(obs, deterministic=True)[0]
        return int(action) if task.discrete else action

    class Evaluate(BaseCallback):
        def _on_step(self) -> bool:
            step = record.counters["step"]
            if cfg.eval.every and step % cfg.eval.every == 0 and step < cfg.steps:
                _evaluate(record, eval_task, policy, lambda: _sb3_weights(model))
            return True

    model.learn(total_timesteps=cfg.steps, callback=Evaluate(), progress_bar=False)
    _evaluate(record, eval_task, policy, lambda: _sb3_weights(model))
    model.save(out / MODEL)  # SB3's own file: PPO.load / SAC.load read it (pvp_hitl.run.sb3_policy)
    record.close_logs()
    return record.finish(_sb3_weights(model))


def run_expert(cfg: RunConfig, out: Path) -> dict[str, Any]:
    """The expert alone: ``steps`` demonstration steps, then its evaluation (see the module doc)."""
    task, eval_task = config_task(cfg), config_task(cfg)
    record = _record(cfg, out, task)
    env = NoviceEnv(task, make_demonstrator(human_from_config(cfg.human, task, cfg.seed), cfg.seed))
    idle = 0 if task.discrete else np.zeros(task.action_space.shape, dtype=np.float32)  # overridden at every step
    env.reset(seed=cfg.seed)
    while record.counters["step"] < cfg.steps:
        _, _, terminated, truncated, rec = env.step(idle)
        _collect(record, rec, terminated, truncated)
        if terminated or truncated:
            env.reset()
    _evaluate(record, eval_task, lambda obs: eval_task.expert(eval_task.state()), dict)
    record.close_logs()
    return record.finish({})


@one_thread()
def run_external(cfg: RunConfig, out: str | Path, *, rerun: bool = False) -> dict[str, Any]:
    """Run ``cfg`` (algo sac, ppo or expert) into the directory ``out``; returns the summary. ``rerun``:
    ``out`` holds this run, unfinished or finished, and it is run again from the start."""
    out = Path(out)
    if not rerun and (out / "steps.csv").exists():
        raise ValueError(f"{out} already holds a run; use --resume {out} to run it again")
    out.mkdir(parents=True, exist_ok=True)
    return run_sb3(cfg, out) if cfg.algo in SB3_ALGOS else run_expert(cfg, out)
