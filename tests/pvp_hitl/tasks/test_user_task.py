"""A user's own task (examples/pendulum_task.py, docs/tasks.md) works everywhere a built-in one does."""

import subprocess
import sys
from pathlib import Path

import pytest
from gymnasium.utils.env_checker import check_env

import pvp_hitl
from pvp_hitl.tasks import register_task, task_class, task_ids

EXAMPLES = Path(__file__).resolve().parents[3] / "examples"
sys.path.insert(0, str(EXAMPLES))
from pendulum_task import Pendulum  # noqa: E402


def test_the_example_expert_swings_up_and_the_oracle_accepts_it():
    task = Pendulum()
    successes = 0
    for seed in list(task.test_seeds)[:5]:
        task.reset(seed=seed)
        while True:
            state = task.state()
            action = task.expert(state)
            assert not task.oracle(state, action)
            _, _, terminated, truncated, info = task.step(action)
            if terminated or truncated:
                break
        successes += info["success"]
    assert successes == 5


def test_a_registered_task_is_known_to_make_task_gym_and_the_novice_env():
    register_task("pendulum-example", Pendulum)
    assert "pendulum-example" in task_ids() and task_class("pendulum-example") is Pendulum
    env = pvp_hitl.make_novice_env("pendulum-example", {"epsilon": 0.1}, seed=0)
    check_env(env, skip_render_check=True)
    import gymnasium as gym

    genv = gym.make("pvp_hitl/task-v0", task="pendulum-example", human="simulated", seed=0)
    genv.reset(seed=0)
    _, reward, _, _, info = genv.step(genv.action_space.sample())
    assert reward == 0.0 and {"intervene", "action_behavior", "cost"} <= set(info)


def test_a_taken_id_is_refused_unless_overwritten():
    register_task("pendulum-twice", Pendulum)
    with pytest.raises(ValueError, match="task id 'pendulum-twice' is taken"):
        register_task("pendulum-twice", "pendulum_task:Other")
    register_task("pendulum-twice", "pendulum_task:Pendulum", overwrite=True)
    with pytest.raises(ValueError, match="is not a subclass of pvp_hitl.tasks.Task"):
        register_task("not-a-task", dict)


def test_the_cli_trains_a_task_given_as_module_and_class(tmp_path):
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "pvp_hitl.cli", "train", "--task", "pendulum_task:Pendulum", "--algo", "pvp",
           "--steps", "250", "--eval-every", "0", "--eval-episodes", "1", "--no-progress", "--set",
           "learner.learning_starts=50", "--out", str(out)]
    env = {**__import__("os").environ, "PYTHONPATH": str(EXAMPLES)}
    subprocess.run(cmd, check=True, capture_output=True, timeout=300, env=env)
    assert (out / "summary.json").exists() and (out / "weights.pt").exists()
