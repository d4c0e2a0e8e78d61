"""pvp_hitl/envs/registration.py: the gymnasium ids as a Gymnasium user reaches them (issue 34, point 3)."""

import subprocess
import sys
import warnings

import gymnasium as gym
import pytest
from gymnasium.utils.env_checker import check_env

import pvp_hitl  # noqa: F401 - registers the ids


def test_an_id_is_made_in_a_fresh_interpreter_without_importing_the_package_first():
    """Gymnasium 1.x has no plugin hook; its "module:id" form imports the module that registers the id."""
    code = ("import gymnasium as gym; env = gym.make('pvp_hitl:pvp_hitl/MiniGrid-Empty-v0'); "
            "obs, info = env.reset(seed=0); print(type(env.unwrapped).__name__, env.metadata['render_fps'])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["NoviceEnv", "10"]


def test_the_generic_id_without_a_task_names_what_is_missing():
    with pytest.raises(ValueError, match=r'needs task=.*known tasks: .*minigrid-tworoom'):
        gym.make("pvp_hitl/task-v0")


def test_check_env_passes_without_a_render_fps_warning():
    env = gym.make("pvp_hitl/MiniGrid-Empty-v0", seed=0).unwrapped
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    assert not [w for w in caught if "render_fps" in str(w.message)]
    assert env.metadata["render_fps"] == 10 and "render_modes" in env.metadata


def test_highways_render_fps_is_its_policy_frequency():
    env = gym.make("pvp_hitl/Highway-v0", seed=0).unwrapped
    assert env.metadata["render_fps"] == env.task.config["policy_frequency"]
    assert type(env).metadata.get("render_fps") is None  # the class stays untouched: per instance
