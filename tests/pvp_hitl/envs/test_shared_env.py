"""The PettingZoo AEC shared-control environment."""

import warnings

import numpy as np
import pytest
from pettingzoo.test import api_test, seed_test

from pvp_hitl import make_shared_env
from pvp_hitl.tasks import EpisodeOver

MINIGRID = ["minigrid-empty", "minigrid-tworoom", "minigrid-fourroom"]
ALL_TASKS = [*MINIGRID, "highway"]


@pytest.mark.parametrize("task_id", ALL_TASKS)
def test_passes_the_pettingzoo_api_test(task_id):
    env = make_shared_env(task_id)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # advisory warnings about Dict spaces (a design choice)
        api_test(env, num_cycles=200, verbose_progress=False)


@pytest.mark.parametrize("task_id", ALL_TASKS)
def test_passes_the_pettingzoo_seed_test(task_id):
    """Two environments reset with the same seed and given the same actions step alike (PettingZoo's seed_test)."""
    made = []  # seed_test closes none of its two: a MetaDrive left open would hold this process's simulator

    def make():
        made.append(make_shared_env(task_id))
        return made[-1]

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            seed_test(make, num_cycles=100)
    finally:
        for env in made:
            env.close()


def test_agents_take_turns_and_the_human_sees_the_novice_proposal():
    env = make_shared_env("minigrid-empty", seed=3)
    assert env.agents == ["novice_0", "human_0"]
    assert env.agent_selection == "novice_0"
    env.step(4)
    assert env.agent_selection == "human_0"
    obs = env.observe("human_0")
    assert obs["novice_action"] == 4
    assert env.observation_space("human_0") is env.observation_space("human_0")
    env.step({"intervene": 1, "action": 2})
    record = env.infos["novice_0"]
    assert record["intervene"] and record["takeover_start"]
    assert record["action_behavior"] == 2 and record["action_novice"] == 4
    assert env.rewards == {"novice_0": 0.0, "human_0": 0.0}


def test_behaviour_action_is_the_novice_action_without_intervention():
    env = make_shared_env("minigrid-empty", seed=3)
    env.step(1)
    env.step({"intervene": 0, "action": 2})
    record = env.infos["human_0"]
    assert record["action_behavior"] == 1
    assert record["violation_behavior"] == record["violation_novice"]


def test_rgb_array_render_returns_frames():
    env = make_shared_env("minigrid-tworoom", seed=0, render_mode="rgb_array")
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.ndim == 3 and frame.shape[2] == 3


@pytest.mark.parametrize(
    "action, message",
    [({"intervene": 2, "action": 0}, "intervene must be 0 or 1"), ({"action": 0}, "keys"),
     ({"intervene": 1, "action": 9}, "outside Discrete")],
)
def test_bad_human_actions_raise_clear_errors(action, message):
    env = make_shared_env("minigrid-empty", seed=0)
    env.step(0)
    with pytest.raises(ValueError, match=message):
        env.step(action)


def test_stepping_after_the_episode_ended_raises():
    env = make_shared_env("minigrid-empty", seed=0)
    while env.agents:
        agent = env.agent_selection
        if env.terminations[agent] or env.truncations[agent]:
            env.step(None)
        elif agent == "novice_0":
            env.step(6)
        else:
            env.step({"intervene": 0, "action": 6})
    with pytest.raises(EpisodeOver):
        env.step(0)


@pytest.mark.parametrize("task_id", ["minigrid-empty", "highway"])
def test_human_observation_flags_a_placeholder_before_the_novice_moved(task_id):
    env = make_shared_env(task_id, seed=0)
    space = env.observation_space("human_0")
    before = env.observe("human_0")
    assert before["novice_moved"] == 0 and space.contains(before)
    novice = env.action_space("novice_0").sample()
    env.step(novice)
    after = env.observe("human_0")
    assert after["novice_moved"] == 1 and space.contains(after)
    np.testing.assert_array_equal(after["novice_action"], env.task.check_action(novice))
    env.step({"intervene": 0, "action": after["novice_action"]})
    if env.agents:  # the next turn starts again without a proposal
        assert env.observe("human_0")["novice_moved"] == 0
    assert env.observation_space("human_0") is space and env.action_space("human_0") is env.action_space("human_0")


def test_a_simulated_human_plays_human_0_through_the_public_state_accessor():
    from human_models import SimulatedHuman

    env = make_shared_env("minigrid-tworoom", seed=1)
    human = SimulatedHuman(env.task.expert, env.task.oracle, seed=0)
    human.reset(seed=1)
    env.step(0)  # turn left: usually not the expert's action
    obs = env.observe("human_0")
    state = env.state_for("human_0")
    assert state is env.core.state
    decision = human.act(obs["observation"], obs["novice_action"], state)
    env.step({"intervene": int(decision.intervene), "action": decision.action})
    assert env.infos["human_0"]["violation_novice"] == decision.violation_novice
    with pytest.raises(ValueError, match="human_0"):
        env.state_for("novice_0")
