"""The parts a run is built of, from its config: its tasks, its human and its replay (docs/design.md, "Runs").

:class:`~pvp_hitl.run.trainer.Trainer` builds its run from them; SB3's and the expert's runs
(:mod:`pvp_hitl.run.external`) make their tasks with :func:`config_task` too.
"""

from __future__ import annotations

import numpy as np

from human_models import Human, NoHuman, WarmStartHuman, make_demonstrator
from pvp_hitl.config import RunConfig
from pvp_hitl.envs.humans import DEVICE_KINDS, as_human, human_from_config
from pvp_hitl.learners.buffers import BalancedSampler, buffer_factory
from pvp_hitl.learners.rounds import round_schedule
from pvp_hitl.learners.variants import Variant
from pvp_hitl.tasks import Task, make_task


def config_task(cfg: RunConfig, render_mode: str | None = None) -> Task:
    """A new instance of the task ``cfg`` names, with its ``task_options`` (training and evaluation alike)."""
    return make_task(cfg.task, render_mode=render_mode, **(cfg.task_options or {}))


def training_task(cfg: RunConfig, task: Task | None = None) -> Task:
    """The task a run trains on: ``task``, else the config's; it renders frames when a person at a device must see
    it (``human.kind`` keyboard or gamepad)."""
    return task or config_task(cfg, "rgb_array" if cfg.human.kind in DEVICE_KINDS else None)


def evaluation_task(cfg: RunConfig, task: Task | None = None) -> Task:
    """The second instance the evaluations run on: ``type(task)()`` for a given ``task``, else the config's."""
    return config_task(cfg) if task is None else type(task)()


def run_human(cfg: RunConfig, variant: Variant, task: Task, human: Human | None = None) -> Human:
    """Who shares control in a run of ``variant`` (``cfg`` resolved): nobody for the RL baselines, else ``human`` or
    the one ``cfg.human`` describes; for bc its demonstrator, in control at every step; for HG-DAgger and IWR
    (:mod:`pvp_hitl.learners.rounds`) the demonstrator of the BC warm start, then the human."""
    if not variant.human:
        return NoHuman()
    human = human_from_config(cfg.human, task, cfg.seed, horizon=cfg.steps) if human is None else as_human(human)
    if variant.offline:
        return make_demonstrator(human, cfg.seed)
    if variant.rounds:
        return WarmStartHuman(human, make_demonstrator(human, cfg.seed), round_schedule(cfg.learner, cfg.steps)[0])
    return human


def run_sampler(cfg: RunConfig, variant: Variant, task: Task) -> BalancedSampler:
    """The run's replay: buffers of ``min(buffer_size, steps)`` transitions, sampled as ``variant`` asks (balanced
    between the human's and the novice's steps or not, with the novice's data or without)."""
    buffers = buffer_factory(min(cfg.learner.buffer_size, cfg.steps), task.observation_space, task.action_space)
    return BalancedSampler(buffers, balanced=variant.balanced, use_novice=variant.novice_data)


def action_dim(task: Task) -> int | None:
    """The length of a continuous task's action vector (None for a discrete task), for the step log's columns."""
    return None if task.discrete else int(np.prod(task.action_space.shape))


__all__ = ["action_dim", "config_task", "evaluation_task", "run_human", "run_sampler", "training_task"]
