"""Rollouts of a fixed novice (pvp_hitl.envs.rollout): the novices, the human's horizon, a steps.csv-shaped log and
totals that agree with it, and the same seed giving the same rollout."""

import gymnasium as gym
import numpy as np
import pytest

from pvp_hitl.envs.rollout import NOVICES, novice_policy, rollout_log, rollout_totals, with_horizon
from runlog.steplog import columns

BOX = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)


def test_each_named_novice_acts_in_its_space_and_a_callable_is_taken_as_is():
    rng = np.random.default_rng(0)
    discrete = gym.spaces.Discrete(7)
    random, biased = (novice_policy(n, discrete, None) for n in ("random", "biased"))
    assert {random(None, rng) for _ in range(200)} == set(range(7))
    forward = [biased(None, rng) for _ in range(1000)]
    assert 0.6 < forward.count(2) / 1000 < 0.75  # 0.6 + 0.4 / 7: forward preferred
    for name in ("random", "biased"):
        action = novice_policy(name, BOX, None)(None, rng)
        assert action.dtype == np.float32 and BOX.contains(action)
    steer = np.mean([novice_policy("biased", BOX, None)(None, rng) for _ in range(500)], axis=0)
    assert steer == pytest.approx([0.5, -0.5], abs=0.05)  # steer right and brake
    env = type("Env", (), {"task": type("T", (), {"expert": staticmethod(lambda s: ("expert at", s))})(),
                           "state": 4})()
    assert novice_policy("expert", discrete, env)(None, rng) == ("expert at", 4)
    own = lambda obs, rng: 1  # noqa: E731
    assert novice_policy(own, discrete, None) is own
    with pytest.raises(ValueError, match="unknown novice 'lazy'; use 'random', 'biased', 'expert' or a callable"):
        novice_policy("lazy", discrete, None)
    assert NOVICES == ("random", "biased", "expert")


def test_a_simulated_humans_horizon_is_the_rollouts_steps_unless_given():
    assert with_horizon({"epsilon": 0.1}, 300) == {"epsilon": 0.1, "horizon": 300}
    assert with_horizon({"kind": "simulated", "horizon": 50}, 300) == {"kind": "simulated", "horizon": 50}
    assert with_horizon({"kind": "keyboard"}, 300) == {"kind": "keyboard"}
    assert with_horizon("none", 300) == "none"


def test_the_log_has_the_steplog_columns_and_totals_count_the_same_rollout():
    human = {"epsilon": 0.1, "kappa": 0.2}
    log = rollout_log("minigrid-empty", human=human, novice="biased", steps=150, seed=3)
    assert list(log.columns) == columns(None) and list(log.step) == list(range(150))
    assert log.episode.is_monotonic_increasing and log.episode.iloc[0] == 0
    totals = rollout_totals("minigrid-empty", human=human, novice="biased", steps=150, seed=3)
    assert totals["steps"] == 150 and totals["human_steps"] == int(log.intervene.sum())
    assert totals["violations"] == int(log.violation_behavior.sum()) and totals["cost"] == pytest.approx(log.cost.sum())
    ended = int((log.terminated | log.truncated).sum())
    assert totals["episodes"] == ended and totals["intervention_rate"] == pytest.approx(log.intervene.mean())
    assert totals["success_rate"] == pytest.approx(totals["successes"] / max(ended, 1))
    assert totals["steps_per_second"] > 0


def test_the_same_seed_gives_the_same_log_and_another_seed_another():
    a, b = (rollout_log("minigrid-empty", human={"epsilon": 0.2}, steps=80, seed=s) for s in (1, 1))
    assert a.equals(b)
    assert not a.equals(rollout_log("minigrid-empty", human={"epsilon": 0.2}, steps=80, seed=2))


@pytest.mark.parametrize("run", [rollout_log, rollout_totals])
def test_a_rollout_of_no_steps_is_refused(run):
    with pytest.raises(ValueError, match="steps must be positive, got 0"):
        run("minigrid-empty", human={}, steps=0, seed=0)
