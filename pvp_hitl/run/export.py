"""``pvp-hitl export RUN --format minari --out DIR``: a run as a Minari dataset (needs the ``minari`` extra).

One Minari episode per episode of ``steps.csv``: observations from ``observations.bin`` (the run must
have ``run.log_observations = true``), actions = the behaviour actions (what was applied), rewards =
the task's reward (which PVP itself never sees), terminations/truncations as logged (an episode the
run's end cut is marked truncated), and in ``infos`` per step: ``action_novice``, ``action_human``,
``intervene``, ``takeover_start``, ``cost`` and the three violation labels.
"""

from __future__ import annotations

import dataclasses
import os
import re
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pvp_hitl.config import RunConfig
from pvp_hitl.tasks import make_task
from runlog.obslog import read_observations
from runlog.schema import BOUND_COLUMNS

INFO_COLUMNS = ("intervene", "takeover_start", "cost", *BOUND_COLUMNS[1:])


def _actions(df: pd.DataFrame, name: str, discrete: bool) -> np.ndarray:
    if discrete:
        return df[name].to_numpy(dtype=np.int64)
    cols = sorted((c for c in df.columns if c.startswith(f"{name}_")), key=lambda c: int(c.rsplit("_", 1)[1]))
    return df[cols].to_numpy(dtype=np.float32)


def env_spec(cfg: RunConfig) -> Any:
    """The gymnasium spec that remakes the run's environment: its task id, task options and simulated human
    (a run with a person at the controls gets the same parameters, simulated), with a string entry point, so
    that Minari's ``recover_environment()`` works in a fresh interpreter (it imports ``pvp_hitl``)."""
    from gymnasium.envs.registration import EnvSpec

    from pvp_hitl.envs.registration import gym_id

    human = {k: v for k, v in dataclasses.asdict(cfg.human).items() if k != "kind" and v is not None}
    return EnvSpec(id=gym_id(cfg.task), entry_point="pvp_hitl.envs.registration:make_gym_env",
                   kwargs={"task": cfg.task, "human": human, **(cfg.task_options or {})})


def export_minari(run: str | Path, out: str | Path, *, dataset_id: str | None = None) -> Any:
    """Write the run in ``run`` as a Minari dataset under ``out``; returns the loaded dataset."""
    try:
        import minari
        from minari.data_collector import EpisodeBuffer
    except ImportError as err:
        raise RuntimeError("export needs the minari extra: pip install 'pvp-hitl[minari]'") from err
    run, out = Path(run), Path(out)
    cfg = RunConfig.load(run / "config.toml", saved=True)
    steps = pd.read_csv(run / "steps.csv")
    observations = read_observations(run)
    task = make_task(cfg.task, **(cfg.task_options or {}))
    expected = len(steps) + steps["episode"].nunique()
    if len(observations) != expected:
        raise ValueError(f"{run}: {len(observations)} logged observations for {len(steps)} steps in "
                         f"{steps['episode'].nunique()} episodes (expected {expected}); the run's logs disagree")
    dataset_id = dataset_id or f"pvp_hitl/{cfg.task}/{re.sub(r'[^A-Za-z0-9_]', '_', run.name)}-v0"
    buffers, row = [], 0
    for k, (_, ep) in enumerate(steps.groupby("episode", sort=True)):
        n = len(ep)
        truncated = ep["truncated"].to_numpy(dtype=bool).copy()
        terminated = ep["terminated"].to_numpy(dtype=bool)
        if not (terminated[-1] or truncated[-1]):
            truncated[-1] = True  # cut by the run's end
        infos = {"action_novice": _actions(ep, "action_novice", task.discrete),
                 "action_human": _actions(ep, "action_human", task.discrete),
                 **{c: ep[c].to_numpy() for c in INFO_COLUMNS}}
        buffers.append(EpisodeBuffer(id=k, observations=np.asarray(observations[row:row + n + 1]),
                                     actions=_actions(ep, "action_behavior", task.discrete),
                                     rewards=ep["reward"].to_numpy(dtype=np.float64), terminations=terminated,
                                     truncations=truncated, infos=infos))
        row += n + 1
    out.mkdir(parents=True, exist_ok=True)
    previous = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(out.resolve())
    try:
        minari.create_dataset_from_buffers(
            dataset_id, buffers, env=env_spec(cfg), observation_space=task.observation_space,
            action_space=task.action_space,
            algorithm_name=cfg.algo, author="pvp-hitl", code_permalink="https://github.com/metadriverse/pvp",
            description=f"pvp-hitl run {run.name}: {cfg.algo} on {cfg.task} with a {cfg.human.kind} human "
                        f"(epsilon {cfg.human.epsilon}, kappa {cfg.human.kappa}, delay {cfg.human.delay})")
        return minari.load_dataset(dataset_id)
    finally:
        if previous is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = previous
