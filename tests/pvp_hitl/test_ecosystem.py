"""pvp-hitl in its ecosystem: gymnasium ids, PettingZoo constructors, render modes, saved policies, extending a
run, figures and metrics (``pvp-hitl eval``, ``train`` and ``export``: tests/pvp_hitl/commands/, run/test_export.py;
the shared ``run_dir``: tests/pvp_hitl/conftest.py)."""

import json
import os
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
from pettingzoo.test import api_test

import pvp_hitl
from pvp_hitl.config import RunConfig
from pvp_hitl.run.evaluation import evaluate
from pvp_hitl.run.trainer import resume, train
from tests.pvp_hitl.fakes import small


@pytest.mark.parametrize("name", ["pvp_hitl/MiniGrid-Empty-v0", "pvp_hitl/MiniGrid-TwoRoom-v0", "pvp_hitl/Highway-v0"])
def test_every_builtin_task_has_a_gymnasium_id_with_the_human_inside(name):
    env = gym.make(name, human={"epsilon": 0.1}, seed=0)
    env.reset(seed=0)
    _, reward, _, _, info = env.step(env.action_space.sample())
    assert reward == 0.0 and "intervene" in info and "action_behavior" in info
    env.close()


def test_pettingzoo_constructors_pass_the_api_test_and_refuse_the_parallel_api():
    api_test(pvp_hitl.env("minigrid-empty", seed=0), num_cycles=20)
    raw = pvp_hitl.raw_env("minigrid-empty", seed=0)
    assert raw.metadata["is_parallelizable"] is False
    from pettingzoo.utils.conversions import aec_to_parallel

    with pytest.raises(AssertionError, match="not generally safe"):  # the human acts after seeing a_n
        aec_to_parallel(pvp_hitl.env("minigrid-empty", seed=0))


def test_render_modes_human_and_rgb_array_on_both_views(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    novice = pvp_hitl.make_novice_env("minigrid-empty", render_mode="rgb_array")
    novice.reset(seed=0)
    assert novice.render().ndim == 3
    novice = pvp_hitl.make_novice_env("minigrid-empty", render_mode="human")
    novice.reset(seed=0)
    assert novice.render() is None  # shown in a window
    novice.close()
    shared = pvp_hitl.env("minigrid-empty", render_mode="human", seed=0)
    shared.render()
    with pytest.raises(ValueError, match="render_mode must be None, 'human' or 'rgb_array', got 'ascii'"):
        pvp_hitl.make_novice_env("minigrid-empty", render_mode="ascii")


def test_a_saved_policy_loads_and_predicts_what_the_run_evaluated(run_dir):
    policy = pvp_hitl.load_policy(run_dir)
    summary = json.loads((run_dir / "summary.json").read_text())
    assert evaluate(policy.task, policy, 3) == pytest.approx(summary["final_eval"])
    obs, _ = policy.task.reset(seed=0)
    assert policy(obs) in range(policy.task.action_space.n)
    with pytest.raises(ValueError, match="which must be 'final' or 'best'"):
        pvp_hitl.load_policy(run_dir, "latest")


def test_predict_has_sb3s_signature_for_one_observation_and_for_a_batch(run_dir):
    policy = pvp_hitl.load_policy(run_dir)
    observations = [policy.task.reset(seed=s)[0] for s in range(3)]
    action, state = policy.predict(observations[0], deterministic=True)
    assert state is None and action == policy(observations[0])
    actions, state = policy.predict(np.stack(observations), state=None, episode_start=np.ones(3, bool))
    assert state is None and actions.shape == (3,) and list(actions) == [policy(o) for o in observations]
    same, _ = policy.predict(np.stack(observations), deterministic=False)  # the novice is deterministic
    assert list(same) == list(actions)
    with pytest.raises(ValueError, match=r"predict: an observation of shape \(7, 7, 3\)"):
        policy.predict(np.zeros((2, 3)))


def test_a_run_shorter_than_checkpoint_every_leaves_a_final_checkpoint(run_dir):
    assert (run_dir / "checkpoint.pt").exists() and (run_dir / "weights.pt").exists()


def test_highway_frames_under_the_dummy_video_driver_are_drawn():
    """SDL's dummy driver gave highway-env all-black frames; the task renders through the offscreen one then."""
    code = ("import numpy as np; from pvp_hitl.tasks import make_task; t = make_task('highway', "
            "render_mode='rgb_array'); t.reset(seed=0); t.step(np.zeros(2, np.float32)); f = t.render(); "
            "print(int(f.min()), int(f.max()))")
    env = {**os.environ, "SDL_VIDEODRIVER": "dummy"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env)
    assert out.returncode == 0, out.stderr
    low, high = map(int, out.stdout.split())
    assert low < high


def test_resume_with_steps_extends_a_finished_run(tmp_path):
    out = tmp_path / "run"
    train(small(steps=130), out)
    summary = resume(out, steps=260)
    steps = pd.read_csv(out / "steps.csv")
    assert summary["total_steps"] == 260 and list(steps.step) == list(range(260))
    assert RunConfig.load(out / "config.toml").steps == 260
    from analysis.runs import load_run

    load_run(out)  # episodes and t stay consistent across the extension
    with pytest.raises(ValueError, match="cannot be shortened"):
        resume(out, steps=100)


def test_figures_come_as_png_and_pdf_with_rates_clipped_to_zero_one(run_dir, tmp_path):
    from analysis.plots import _band, plot_learning_curves

    png = plot_learning_curves([run_dir, run_dir], tmp_path / "curves.png")
    assert png.exists() and png.with_suffix(".pdf").exists()

    class Axis:
        def fill_between(self, x, low, high, **kwargs):
            self.low, self.high = low, high

    ax = Axis()
    _band(ax, np.arange(3.0), np.array([0.0, 0.5, 1.0]), np.array([0.3, 0.3, 0.3]), "C0", rate=True)
    assert ax.low.min() >= 0.0 and ax.high.max() <= 1.0
    _band(ax, np.arange(3.0), np.array([0.0, 0.5, 1.0]), np.array([0.3, 0.3, 0.3]), "C0", rate=False)
    assert ax.low.min() < 0.0


def test_training_metrics_read_the_test_split_and_count_crash_events(run_dir):
    from analysis.metrics import training_metrics

    metrics = training_metrics(run_dir)
    summary = json.loads((run_dir / "summary.json").read_text())
    assert metrics["test_success_rate"] == summary["final_eval"]["success_rate"]
    assert metrics["crash_events"] == summary["crash_events"] == 0 and metrics["mismatches"] == []
