"""SharedControl.step: the behaviour action, the takeover flags and the oracle labels of the step record."""

from __future__ import annotations

import numpy as np
import pytest

from pvp_hitl.envs.shared_control import RECORD_KEYS, SharedControl
from pvp_hitl.tasks import make_task
from pvp_hitl.tasks.base import EpisodeOver

TASKS = ["minigrid-empty", "highway"]


class CountingOracle:
    """Wraps a task's oracle and records every (state, action) it is asked about."""

    def __init__(self, oracle) -> None:
        self.oracle, self.calls = oracle, []

    def __call__(self, state, action):
        self.calls.append((state, action))
        return self.oracle(state, action)

    def violating_action(self, state, rng):
        return self.oracle.violating_action(state, rng)


def _shared(task_id: str, seed: int = 3, **task_kwargs):
    task = make_task(task_id, **task_kwargs)
    pure = task.oracle
    counter = task.oracle = CountingOracle(pure)  # before SharedControl reads it
    sc = SharedControl(task)
    obs, _ = sc.reset(seed=seed)
    return task, sc, obs, pure, counter


def _same(a, b) -> bool:
    return bool(np.array_equal(a, b)) if isinstance(a, np.ndarray) else a == b


def _random_action(task):
    a = task.action_space.sample()
    return int(a) if task.discrete else a


def _script(task, state, t: int):
    """(a_n, intervene, a_h) for step t: takeovers of 1-3 steps separated by gaps; a_h is a_n, the expert's
    action or a random one in turn."""
    a_n = _random_action(task)
    intervene = (t % 7) in (1, 2, 3, 5)  # starts at t % 7 == 1 and 5
    a_h = (a_n, task.expert(state), _random_action(task))[t % 3]
    return a_n, int(intervene), a_h


def _steady_action(task, sc):
    """An action that does not end the episode soon: turning left on MiniGrid, the expert's on highway."""
    return 0 if task.discrete else task.expert(sc.state)


@pytest.mark.parametrize("task_id", TASKS)
def test_records_follow_the_behaviour_takeover_and_oracle_rules(task_id):
    task, sc, _, pure, counter = _shared(task_id)
    task.action_space.seed(0)
    was_intervening, t_episode, seen = False, 0, {"c_n": set(), "c_h": set(), "intervene": set()}
    for t in range(24):
        state = task.state()  # the pre-step snapshot
        a_n, intervene, a_h = _script(task, state, t)
        want = {"n": pure(state, a_n), "h": pure(state, a_h)}
        obs, rec = sc.step(a_n, intervene, a_h)
        assert set(RECORD_KEYS) <= set(rec), set(RECORD_KEYS) - set(rec)
        assert rec["t"] == t_episode
        assert rec["intervene"] == bool(intervene)
        assert _same(rec["action_novice"], a_n) and _same(rec["action_human"], a_h)
        assert _same(rec["action_behavior"], a_h if intervene else a_n)
        assert rec["takeover_start"] == (bool(intervene) and not was_intervening)
        assert rec["violation_novice"] == want["n"]
        assert rec["violation_human"] == want["h"]
        assert rec["violation_behavior"] == (want["h"] if intervene else want["n"])
        assert bool(rec["violation_behavior"]) == bool(pure(state, rec["action_behavior"]))
        seen["c_n"].add(bool(want["n"]))
        seen["c_h"].add(bool(want["h"]))
        seen["intervene"].add(bool(intervene))
        was_intervening, t_episode = bool(intervene), t_episode + 1
        if rec["terminated"] or rec["truncated"]:
            sc.reset(seed=t)
            was_intervening, t_episode = False, 0
    assert seen["intervene"] == seen["c_h"] == {True, False}  # the labels exercised both ways
    assert any(seen["c_n"]), "the novice never violated, so C(s, a_n) = 1 was not exercised"


@pytest.mark.parametrize("task_id", TASKS)
def test_the_behaviour_action_is_what_the_task_applies(task_id):
    """Two copies of the task from the same seed: one stepped by SharedControl, one by the action it reports."""
    task, sc, _, _, _ = _shared(task_id, seed=5)
    twin = make_task(task_id)
    twin.reset(seed=5)
    task.action_space.seed(1)
    for t in range(12):
        a_n, intervene, a_h = _script(task, task.state(), t)
        obs, rec = sc.step(a_n, intervene, a_h)
        obs_twin, reward, terminated, truncated, _ = twin.step(rec["action_behavior"])
        assert np.array_equal(obs, obs_twin), t
        assert (rec["reward"], rec["terminated"], rec["truncated"]) == (reward, terminated, truncated)
        if terminated or truncated:
            break


@pytest.mark.parametrize("task_id", TASKS)
def test_takeover_start_only_on_the_first_step_of_each_takeover(task_id):
    task, sc, _, _, _ = _shared(task_id)
    pattern = [0, 1, 1, 1, 0, 1, 0, 0, 1, 1]
    starts = []
    for intervene in pattern:
        a = _steady_action(task, sc)
        _, rec = sc.step(a, intervene, a)
        starts.append(rec["takeover_start"])
        assert not (rec["terminated"] or rec["truncated"])
    assert starts == [False, True, False, False, False, True, False, False, True, False]


@pytest.mark.parametrize("task_id", TASKS)
def test_a_takeover_running_at_reset_does_not_carry_into_the_next_episode(task_id):
    task, sc, _, _, _ = _shared(task_id)
    a = _steady_action(task, sc)
    sc.step(a, 1, a)
    sc.reset(seed=4)
    a = _steady_action(task, sc)
    _, rec = sc.step(a, 1, a)
    assert rec["takeover_start"] and rec["t"] == 0


@pytest.mark.parametrize("task_id", TASKS)
def test_a_passed_violation_novice_is_used_instead_of_the_oracle(task_id):
    task, sc, _, pure, counter = _shared(task_id)
    task.action_space.seed(2)
    a_n = 2 if task.discrete else task.action_space.sample()
    a_h = 0 if task.discrete else task.action_space.sample()
    state = task.state()
    truth = bool(pure(state, a_n))
    _, rec = sc.step(a_n, 0, a_h, violation_novice=not truth)  # deliberately wrong: it must be trusted
    assert rec["violation_novice"] == (not truth)
    assert rec["violation_behavior"] == (not truth)
    assert len(counter.calls) == 1 and _same(counter.calls[0][1], a_h)  # only C(s, a_h) was asked
    assert rec["violation_human"] == pure(state, a_h)


@pytest.mark.parametrize("task_id", TASKS)
def test_the_human_label_is_not_re_evaluated_when_a_h_equals_a_n(task_id):
    task, sc, _, pure, counter = _shared(task_id)
    task.action_space.seed(3)
    a_n = 2 if task.discrete else task.action_space.sample()
    a_h = a_n if task.discrete else a_n.copy()  # equal by value, a different object
    state = task.state()
    _, rec = sc.step(a_n, 1, a_h)
    assert len(counter.calls) == 1
    assert rec["violation_human"] == rec["violation_novice"] == pure(state, a_n)
    counter.calls.clear()
    _, rec = sc.step(a_n, 0, a_n, violation_novice=True)
    assert counter.calls == [] and rec["violation_human"] is True and rec["violation_behavior"] is True
    other = 1 if task.discrete else np.where(a_n > 0, a_n - 0.5, a_n + 0.5).astype(np.float32)
    _, rec = sc.step(a_n, 0, other)
    assert len(counter.calls) == 2  # different actions: both are asked


@pytest.mark.parametrize("task_id", TASKS)
@pytest.mark.parametrize("intervene", [2, -1, "yes", 0.5, None])
def test_bad_intervene_values_are_refused_before_anything_happens(task_id, intervene):
    task, sc, _, _, counter = _shared(task_id)
    a = 2 if task.discrete else task.action_space.sample()
    before = task.state()
    with pytest.raises(ValueError, match="intervene"):
        sc.step(a, intervene, a)
    assert sc.t == 0 and counter.calls == []
    assert task.state() == before if task.discrete else np.array_equal(task.state().ego_pos, before.ego_pos)
    _, rec = sc.step(a, np.int64(1), a)  # numpy integers and bools are fine
    assert rec["intervene"] is True and rec["t"] == 0
    _, rec = sc.step(a, False, a)
    assert rec["intervene"] is False


@pytest.mark.parametrize("task_id, kwargs", [("minigrid-empty", {}), ("highway", {"duration": 1})])
def test_stepping_after_the_episode_ended_raises_episode_over(task_id, kwargs):
    task, sc, _, _, _ = _shared(task_id, seed=0, **kwargs)
    for _ in range(task.max_episode_steps):
        a = task.expert(sc.state)
        _, rec = sc.step(a, 1, a)
        if rec["terminated"] or rec["truncated"]:
            break
    else:
        raise AssertionError("the episode did not end")
    with pytest.raises(EpisodeOver):
        sc.step(a, 0, a)
    with pytest.raises(EpisodeOver):  # also when the human takes over
        sc.step(a, 1, a)
    sc.reset(seed=1)
    _, rec = sc.step(a, 0, a)
    assert rec["t"] == 0
