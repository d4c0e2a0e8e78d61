"""The batched engine (docs/design.md, "The batched engine"): K runs in one process, each run's files
exactly those of its single run."""

import json

import pandas as pd
import pytest
import torch

from pvp_hitl.config import RunConfig
from pvp_hitl.run.batched import Group, train_group
from pvp_hitl.run.trainer import TIMING_KEYS, NonFiniteLoss, resume, train
from pvp_hitl.tasks.minigrid import EmptyRandom6x6
from tests.pvp_hitl.run.stop_signals import stop_at


def _cfg(task, algo, seed, steps, **human):
    learner = {"batch_size": 32, "learning_starts": 20, "gradient_steps": 2, "buffer_size": 5000}
    if task == "highway":
        learner = {"learning_starts": 60, "buffer_size": 5000}
    learner["precision"] = "fp32"  # bit for bit is promised in fp32 ("auto" is bf16 for TD3 on some CPUs)
    return RunConfig.from_dict({
        "task": task, "algo": algo, "steps": steps, "seed": seed, "human": {"epsilon": 0.0, "kappa": 0.0, **human},
        "learner": learner, "eval": {"every": steps // 2, "episodes": 2},
        "run": {"checkpoint_every": steps // 3, "progress": False}})


def _same_run(a, b):
    """The files of two runs agree exactly (timings aside)."""
    for name in ("steps.csv", "eval.csv"):
        pd.testing.assert_frame_equal(pd.read_csv(a / name), pd.read_csv(b / name))
    for name in ("weights.pt", "best.pt"):
        wa, wb = (torch.load(d / name, weights_only=True) for d in (a, b))
        assert wa.keys() == wb.keys() and all(torch.equal(wa[k], wb[k]) for k in wa), name
    sa, sb = (json.loads((d / "summary.json").read_text()) for d in (a, b))
    untimed = lambda s: {k: v for k, v in s.items() if k not in TIMING_KEYS}  # noqa: E731
    assert untimed(sa) == untimed(sb)


@pytest.mark.parametrize(("task", "algo", "steps"), [("highway", "pvp", 160), ("minigrid-empty", "pvp", 300),
                                                      ("minigrid-empty", "dqn", 200)])
def test_each_run_of_a_group_is_bit_identical_to_its_single_run(tmp_path, task, algo, steps):
    cfgs = [_cfg(task, algo, 0, steps), _cfg(task, algo, 1, steps, kappa=0.3), _cfg(task, algo, 2, steps, epsilon=0.2)]
    results = train_group(cfgs, [tmp_path / f"g{k}" for k in range(3)])
    assert all(isinstance(r, dict) for r in results), results
    for k, cfg in enumerate(cfgs):
        train(cfg, tmp_path / f"s{k}")
        _same_run(tmp_path / f"g{k}", tmp_path / f"s{k}")


class NaNRewardLater(EmptyRandom6x6):
    """minigrid-empty whose task reward turns NaN after 120 steps (poisons the DQN baseline's loss)."""

    def __init__(self, **kw):
        super().__init__(**kw)
        self.steps = 0

    def _step(self, action):
        obs, reward, terminated, truncated, info = super()._step(action)
        self.steps += 1
        return obs, float("nan") if self.steps > 120 else reward, terminated, truncated, info


def test_a_run_that_fails_in_a_group_leaves_its_siblings_running(tmp_path):
    cfgs = [_cfg("minigrid-empty", "dqn", k, 300) for k in range(3)]
    tasks = [None, NaNRewardLater(), None]
    results = Group(cfgs, [tmp_path / f"g{k}" for k in range(3)], tasks=tasks).run()
    assert isinstance(results[1], NonFiniteLoss)
    assert not (tmp_path / "g1" / "summary.json").exists()
    for k in (0, 2):
        assert isinstance(results[k], dict)
        train(cfgs[k], tmp_path / f"s{k}")
        _same_run(tmp_path / f"g{k}", tmp_path / f"s{k}")


def test_a_group_refuses_runs_of_different_algorithms(tmp_path):
    with pytest.raises(ValueError, match="share task and algorithm"):
        Group([_cfg("minigrid-empty", "dqn", 0, 100), _cfg("minigrid-empty", "pvp", 0, 100)],
              [tmp_path / "a", tmp_path / "b"])


def test_a_grouped_run_extends_as_a_single_run_from_its_checkpoint(tmp_path):
    cfgs = [_cfg("minigrid-empty", "pvp", k, 150) for k in range(2)]
    train_group(cfgs, [tmp_path / "g0", tmp_path / "g1"])
    train(cfgs[0], tmp_path / "s0")
    for name in ("g0", "s0"):
        resume(tmp_path / name, steps=240)  # the single run's --resume DIR --steps N on a grouped run
    _same_run(tmp_path / "g0", tmp_path / "s0")


def test_a_stop_signal_checkpoints_every_run_of_a_group_and_the_resumed_group_ends_as_single_runs(tmp_path):
    cfgs = [_cfg("minigrid-empty", "pvp", k, 300) for k in range(2)]
    outs = [tmp_path / "g0", tmp_path / "g1"]
    results = Group(cfgs, outs, tasks=[stop_at(100), None]).run()  # the stop reaches the whole process
    for out, result in zip(outs, results, strict=True):
        assert result["stopped_by"] == "SIGINT" and result["total_steps"] < 300, result
        assert json.loads((out / "summary.json").read_text())["stopped_by"] == "SIGINT"
    assert Group(cfgs, outs, resume=True).run()[0]["stopped_by"] is None
    for k, cfg in enumerate(cfgs):
        train(cfg, tmp_path / f"s{k}")
        _same_run(outs[k], tmp_path / f"s{k}")


def test_the_bound_monitor_stops_one_run_of_a_group_and_its_siblings_train_on_as_single_runs(tmp_path):
    """run.monitor_bound in a group (a sweep's --batch): the delayed human checked as kappa = 0 is stopped
    at the episode its tight verdict became violated, the honest one trains to its steps; each run's files,
    bound_monitor.csv included, are those of its single run."""
    monitor = {"monitor_bound": "stop", "checkpoint_every": 100, "progress": False}
    cfgs = [RunConfig.from_dict({**_cfg("minigrid-empty", "pvp", seed, 300, **human).to_dict(), "run": monitor})
            for seed, human in ((0, {"delay": 2, "epsilon": 0.1}), (1, {"kappa": 0.3, "epsilon": 0.1}))]
    results = train_group(cfgs, [tmp_path / f"g{k}" for k in range(2)])
    assert [r["stopped_by"] for r in results] == ["bound_monitor", None]
    assert results[0]["total_steps"] < 300 == results[1]["total_steps"]
    for k, cfg in enumerate(cfgs):
        train(cfg, tmp_path / f"s{k}")
        _same_run(tmp_path / f"g{k}", tmp_path / f"s{k}")
        assert (tmp_path / f"g{k}" / "bound_monitor.csv").read_text() == \
            (tmp_path / f"s{k}" / "bound_monitor.csv").read_text()
