"""The novice's gymnasium view with the human folded inside."""

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from human_models import SimulatedHuman
from pvp_hitl import make_novice_env, make_task
from runlog.schema import RECORD_KEYS

MINIGRID = ["minigrid-empty", "minigrid-tworoom", "minigrid-fourroom"]
ALL_TASKS = [*MINIGRID, "highway"]


@pytest.mark.parametrize("task_id", ALL_TASKS)
def test_passes_the_gymnasium_env_checker(task_id):
    check_env(make_novice_env(task_id, {"epsilon": 0.1, "kappa": 0.1}, seed=0), skip_render_check=True)


def test_every_step_info_carries_the_full_record():
    env = make_novice_env("minigrid-tworoom", "expert", seed=0)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(200):
        _, reward, terminated, truncated, info = env.step(int(rng.integers(7)))
        assert reward == 0.0  # reward-free; the task reward is in info
        assert set(RECORD_KEYS) <= set(info)
        a = info["action_human"] if info["intervene"] else info["action_novice"]
        assert info["action_behavior"] == a
        expected = info["violation_human"] if info["intervene"] else info["violation_novice"]
        assert info["violation_behavior"] == expected
        if terminated or truncated:
            env.reset()


def test_a_perfect_human_never_lets_a_violation_through():
    env = make_novice_env("minigrid-fourroom", "expert", seed=1)
    env.reset(seed=1)
    rng = np.random.default_rng(1)
    for _ in range(500):
        _, _, terminated, truncated, info = env.step(int(rng.integers(7)))
        assert not info["violation_behavior"]
        if terminated or truncated:
            env.reset()


def test_same_seed_same_episode_layouts_and_decisions():
    def run(seed):
        env = make_novice_env("minigrid-tworoom", {"epsilon": 0.3, "kappa": 0.3}, seed=seed)
        env.reset(seed=seed)
        rng = np.random.default_rng(0)
        out = []
        for _ in range(300):
            _, _, te, tr, info = env.step(int(rng.integers(7)))
            out.append((info["intervene"], info["action_human"]))
            if te or tr:
                env.reset()
        return out

    assert run(5) == run(5)
    assert run(5) != run(6)


def test_test_seeds_are_walked_in_order():
    task = make_task("minigrid-empty")
    env = make_novice_env(task, "none", seeds="test")
    seeds = [env.reset()[1]["task_seed"] for _ in range(3)]
    assert seeds == list(task.test_seeds[:3])


def test_a_prebuilt_simulated_human_is_used_as_given():
    task = make_task("minigrid-empty")
    human = SimulatedHuman(task.expert, task.oracle, kappa=1.0, seed=0)
    env = make_novice_env(task, human)
    env.reset(seed=0)
    for _ in range(50):
        _, _, te, tr, info = env.step(6)  # always a violation, always missed
        assert not info["intervene"]
        if te or tr:
            env.reset()


def test_unknown_human_kind_is_an_error():
    with pytest.raises(ValueError, match="unknown human 'robot'"):
        make_novice_env("minigrid-empty", "robot")
