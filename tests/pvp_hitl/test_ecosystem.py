"""pvp-hitl in its ecosystem: gymnasium ids, PettingZoo constructors, render modes, saved policies,
``pvp-hitl eval``, extending a run, and a conventional CLI."""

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
from pvp_hitl.cli import main as cli
from pvp_hitl.config import RunConfig
from pvp_hitl.run.evaluation import evaluate
from pvp_hitl.run.trainer import resume, train


def small(steps=200, **overrides):
    data = {"task": "minigrid-empty", "algo": "pvp", "steps": steps, "seed": 0,
            "learner": {"batch_size": 32, "learning_starts": 50, "gradient_steps": 2, "buffer_size": 5000},
            "eval": {"every": 0, "episodes": 3}, "run": {"checkpoint_every": 10_000, "progress": False}}
    data.update(overrides)
    return RunConfig.from_dict(data)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("eco") / "run"
    train(small(), out)
    return out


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


def test_a_video_of_blank_frames_is_an_error_that_names_the_cause_and_the_fix(run_dir, tmp_path, monkeypatch,
                                                                              capsys):
    from pvp_hitl.tasks.minigrid import MiniGridTask

    blank = np.zeros((64, 64, 3), np.uint8)  # a renderer that draws nothing
    monkeypatch.setattr(MiniGridTask, "render", lambda self: blank)
    video = tmp_path / "blank.mp4"
    assert cli(["eval", str(run_dir), "--episodes", "1", "--video", str(video)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "frames are blank" in err and "SDL_VIDEODRIVER=offscreen" in err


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


def test_pvp_hitl_eval_gives_metrics_and_a_video_with_takeovers_marked(run_dir, tmp_path, capsys):
    video = tmp_path / "episodes.mp4"
    assert cli(["eval", str(run_dir), "--episodes", "2", "--human", "simulated", "--video", str(video)]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["episodes"] == 2 and 0 <= result["takeover_rate"] <= 1 and video.stat().st_size > 1000
    import imageio.v2 as imageio

    reader = imageio.get_reader(video)
    assert reader.count_frames() == result["steps"]
    top = [reader.get_data(i)[1:4, 20:-20].reshape(-1, 3).mean(axis=0) for i in range(result["steps"])]
    red = [bool(r > 150 and g < 100) for r, g, _ in top]  # the border survives the codec as red-ish
    assert sum(red) == round(result["takeover_rate"] * result["steps"])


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


def test_resume_refuses_flags_that_would_change_the_run(run_dir, capsys):
    assert cli(["train", "--resume", str(run_dir), "--algo", "dqn", "--epsilon", "0.2"]) == 2
    err = capsys.readouterr().err
    assert "--algo, --epsilon would change it" in err


def test_set_reaches_any_config_key_and_version_and_help_are_there(tmp_path, capsys):
    from pvp_hitl.commands.train import config_from_args
    from pvp_hitl.commands.train import parser as _train_parser

    args = _train_parser().parse_args(["--set", "learner.lr=3e-4", "--set", "human.delay=2", "--set",
                                       "learner.hidden=[64, 64]", "--set", "task=minigrid-fourroom"])
    cfg = config_from_args(args)
    assert (cfg.learner.lr, cfg.human.delay, cfg.learner.hidden, cfg.task) == (3e-4, 2, [64, 64], "minigrid-fourroom")
    assert cli(["--version"]) == 0 and capsys.readouterr().out.startswith("pvp-hitl ")
    help_text = _train_parser().format_help()
    for flag in ("--task", "--algo", "--steps", "--epsilon", "--kappa", "--delay", "--set", "--resume"):
        assert flag in help_text
    assert "default 10000" in help_text.replace("\n", " ").replace("  ", " ")
    assert np.isfinite(cfg.learner.lr)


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


def test_a_run_exports_to_minari_and_loads_back(tmp_path, capsys):
    import minari

    out = tmp_path / "run"
    train(small(steps=130, run={"log_observations": True, "progress": False, "checkpoint_every": 50}), out)
    resume(out, steps=170)  # an extension after a cut episode keeps the observation log aligned
    assert cli(["export", str(out), "--out", str(tmp_path / "datasets")]) == 0
    assert "episodes" in capsys.readouterr().out
    import os

    os.environ["MINARI_DATASETS_PATH"] = str(tmp_path / "datasets")
    try:
        dataset = minari.load_dataset("pvp_hitl/minigrid-empty/run-v0")
    finally:
        os.environ.pop("MINARI_DATASETS_PATH")
    steps = pd.read_csv(out / "steps.csv")
    assert dataset.total_steps == len(steps) == 170 and dataset.total_episodes == steps.episode.nunique()
    episodes = list(dataset.iterate_episodes())
    first = steps[steps.episode == 0]
    assert list(episodes[0].actions) == list(first.action_behavior)
    assert list(episodes[0].infos["action_novice"]) == list(first.action_novice)
    assert list(episodes[0].infos["intervene"]) == list(first.intervene)
    obs, _ = pvp_hitl.make_novice_env("minigrid-empty", "none").reset(seed=0)  # the run's first layout
    assert np.array_equal(episodes[0].observations[0], obs) and len(episodes[0].observations) == len(first) + 1
    with pytest.raises(SystemExit):
        cli(["export", str(out)])  # --out is required
    code = ("import os, minari; os.environ['MINARI_DATASETS_PATH'] = os.sys.argv[1]; "
            "env = minari.load_dataset('pvp_hitl/minigrid-empty/run-v0').recover_environment(); "
            "obs, _ = env.reset(seed=0); print(env.spec.id, env.spec.kwargs['task'], obs.shape)")
    fresh = subprocess.run([sys.executable, "-c", code, str(tmp_path / "datasets")], capture_output=True, text=True,
                           timeout=300)  # a fresh interpreter: pvp_hitl is imported by the spec's entry point
    assert fresh.returncode == 0, fresh.stderr
    assert fresh.stdout.split() == ["pvp_hitl/MiniGrid-Empty-v0", "minigrid-empty", "(7,", "7,", "3)"]


def test_training_metrics_read_the_test_split_and_count_crash_events(run_dir):
    from analysis.metrics import training_metrics

    metrics = training_metrics(run_dir)
    summary = json.loads((run_dir / "summary.json").read_text())
    assert metrics["test_success_rate"] == summary["final_eval"]["success_rate"]
    assert metrics["crash_events"] == summary["crash_events"] == 0 and metrics["mismatches"] == []
