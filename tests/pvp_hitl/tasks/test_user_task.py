"""A user's own task (examples/pendulum_task.py, docs/tasks.md) works everywhere a built-in one does."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
from gymnasium.utils.env_checker import check_env

import pvp_hitl
from pvp_hitl.config import RunConfig
from pvp_hitl.run.trainer import train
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


def test_the_cli_trains_a_task_registered_by_the_users_code(tmp_path):
    out = tmp_path / "run"
    argv = ["train", "--task", "pendulum", "--algo", "pvp", "--steps", "250", "--eval-every", "0", "--eval-episodes",
            "1", "--no-progress", "--set", "learner.learning_starts=50", "--out", str(out)]
    code = ("import sys, pvp_hitl; pvp_hitl.register_task('pendulum', 'pendulum_task:Pendulum'); "
            f"from pvp_hitl.cli import main; sys.exit(main({argv!r}))")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(EXAMPLES), os.environ.get("PYTHONPATH", "")])}
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, timeout=300, env=env)
    assert (out / "summary.json").exists() and (out / "weights.pt").exists()


def test_a_module_class_id_resolves_only_when_registered_and_imports_nothing_else():
    register_task("pendulum-example", Pendulum)
    assert task_class("pendulum_task:Pendulum") is Pendulum  # the path of a registered class
    with pytest.raises(ValueError, match=r"'this:Task' is a module:Class path that no code registered.*"
                                         r"pvp_hitl.register_task\('my-task', 'this:Task'\)"):
        task_class("this:Task")
    assert "this" not in sys.modules  # `import this` prints the Zen of Python: it was imported before the check


def _evil_run(tmp_path):
    """A finished run whose config.toml names ``evil:Task``, with an evil.py beside it that would write MARKER,
    and a minigrid.py that would shadow the library's if the run directory were importable."""
    run = tmp_path / "run"
    cfg = RunConfig.from_dict({"task": "minigrid-empty", "steps": 60, "learner": {"batch_size": 16,
                               "learning_starts": 20}, "eval": {"every": 0, "episodes": 1}, "run": {"progress": False}})
    train(cfg, run)
    marker = tmp_path / "MARKER"
    payload = f"from pathlib import Path\nPath({str(marker)!r}).write_text('ran')\n"
    (run / "evil.py").write_text(payload + "from pvp_hitl.tasks.minigrid import EmptyRandom6x6 as Task\n")
    (run / "minigrid.py").write_text(payload)
    return run, marker


def test_code_beside_a_runs_config_is_never_run_by_eval_or_resume(tmp_path):
    run, marker = _evil_run(tmp_path)
    good = (run / "config.toml").read_text()
    cli = [sys.executable, "-m", "pvp_hitl.cli"]
    for argv in (["eval", ".", "--episodes", "1"], ["train", "--resume", ".", "--steps", "80", "--no-progress"]):
        (run / "config.toml").write_text(good.replace('task = "minigrid-empty"', 'task = "evil:Task"'))
        done = subprocess.run(cli + argv, cwd=run, capture_output=True, text=True, timeout=300)
        assert done.returncode == 2 and not marker.exists(), (argv, done.stderr)  # refused as an edited config
        assert done.stderr.count("\n") == 1 and ("config.toml differs from what the run wrote" in done.stderr
                                                 or "'evil:Task' is a module:Class path" in done.stderr)
        # told to go on with the edited file, the task id itself is refused, still without importing evil.py
        done = subprocess.run(cli + argv + ["--allow-edited"], cwd=run, capture_output=True, text=True, timeout=300)
        assert done.returncode == 2 and not marker.exists(), (argv, done.stderr)
        last = done.stderr.splitlines()[-1]
        assert "'evil:Task' is a module:Class path that no code registered" in last and "config.toml" in last
        assert "Traceback" not in done.stderr
        (run / "config.toml").write_text(good)  # the run's own task: the files there still are not imported
        done = subprocess.run(cli + argv, cwd=run, capture_output=True, text=True, timeout=300)
        assert done.returncode == 0 and not marker.exists(), (argv, done.stderr)


def test_a_user_tasks_options_are_its_constructors_keywords_and_its_time_limit_bounds_the_delay(tmp_path):
    register_task("pendulum-example", Pendulum)
    assert Pendulum.check_options({}) is None  # known only once built: the trainer checks it then
    with pytest.raises(ValueError, match=r"task 'pendulum' takes no option 'mass' \(task_options.mass\); its "
                                         r"options: none"):
        Pendulum.check_options({"mass": 2.0})
    cfg = RunConfig.from_dict({"task": "pendulum-example", "steps": 100, "human": {"delay": 200},
                               "run": {"progress": False}})
    with pytest.raises(ValueError, match=r"human.delay must be < 200 \(the time limit of task 'pendulum-example'"):
        train(cfg, tmp_path / "run")
    assert not (tmp_path / "run").exists()
