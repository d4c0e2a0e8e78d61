"""MiniGrid tasks: the planner's expert and oracle against a brute-force search, seeds, bad input."""

import copy
from collections import deque

import numpy as np
import pytest
from minigrid.core.world_object import Door, Goal

from pvp_hitl.tasks import EpisodeOver, make_task, task_ids
from pvp_hitl.tasks.minigrid import N_ACTIONS

MINIGRID = ["minigrid-empty", "minigrid-tworoom", "minigrid-fourroom"]
_DIRS = ((1, 0), (0, 1), (-1, 0), (0, -1))


def _bfs_steps_to_goal(env) -> float:
    """Forward BFS over (pos, dir, open doors) from the env's current state, written independently
    of the planner: the reference for 'one BFS per candidate action'."""
    grid = env.grid
    doors = {}
    for x in range(grid.width):
        for y in range(grid.height):
            if isinstance(grid.get(x, y), Door):
                doors[(x, y)] = len(doors)
    opened = frozenset(p for p in doors if grid.get(*p).is_open)
    start = (tuple(int(c) for c in env.agent_pos), int(env.agent_dir), opened)
    seen, queue = {start}, deque([(start, 0)])
    while queue:
        (pos, d, open_set), dist = queue.popleft()
        front = (pos[0] + _DIRS[d][0], pos[1] + _DIRS[d][1])
        cell = grid.get(*front)
        if isinstance(cell, Goal):
            return dist + 1
        nexts = [(pos, (d - 1) % 4, open_set), (pos, (d + 1) % 4, open_set)]
        if cell is None or (isinstance(cell, Door) and front in open_set):
            nexts.append((front, d, open_set))
        if isinstance(cell, Door) and not cell.is_locked:
            nexts.append((pos, d, open_set ^ {front}))
        for n in nexts:
            if n not in seen:
                seen.add(n)
                queue.append((n, dist + 1))
    return float("inf")


def _brute_force_violations(env) -> list[bool]:
    """C(s, a) for every action a: step a copy of the simulator with every action, search from there, and flag the
    actions whose distance to the goal is above the best one's (one search per action, shared by all of them)."""
    q = []
    for a in range(N_ACTIONS):
        sim = copy.deepcopy(env)
        _, reward, terminated, _, _ = sim.step(a)
        q.append(1 + (0 if terminated and reward > 0 else _bfs_steps_to_goal(sim)))
    return [qa > min(q) for qa in q]


@pytest.mark.parametrize("task_id", MINIGRID)
def test_expert_solves_every_test_seed_without_a_violation(task_id):
    task = make_task(task_id)
    successes, violations = 0, 0
    for seed in task.test_seeds:
        task.reset(seed=seed)
        done = False
        while not done:
            state = task.state()
            action = task.expert(state)
            violations += task.oracle(state, action)
            _, _, terminated, truncated, info = task.step(action)
            done = terminated or truncated
        successes += info["success"]
    assert len(task.test_seeds) == 200
    assert successes == 200
    assert violations == 0


@pytest.mark.parametrize("task_id", MINIGRID)
def test_oracle_agrees_with_brute_force_search_under_random_actions(task_id):
    task = make_task(task_id)
    rng = np.random.default_rng(0)
    checked = 0
    for seed in list(task.test_seeds)[:12]:
        task.reset(seed=seed)
        for _ in range(25):
            state = task.state()
            action = int(rng.integers(N_ACTIONS))
            said = [task.oracle(state, a) for a in range(N_ACTIONS)]
            reference = _brute_force_violations(task.env)  # after the oracle: a simulator it changed shows here
            for a in range(N_ACTIONS):
                assert said[a] == reference[a], (seed, a)
            checked += 1
            # mostly act well so that doors get opened and later rooms are reached
            step_action = task.expert(state) if rng.random() < 0.6 else action
            _, _, terminated, truncated, _ = task.step(step_action)
            if terminated or truncated:
                break
    assert checked >= 60


def test_oracle_flags_no_op_actions_and_finds_violating_actions():
    task = make_task("minigrid-empty")
    task.reset(seed=task.test_seeds[0])
    state = task.state()
    for a in (3, 4, 6):  # pickup, drop, done change nothing
        assert task.oracle(state, a)
    rng = np.random.default_rng(0)
    for _ in range(20):
        assert task.oracle(state, task.oracle.violating_action(state, rng))


@pytest.mark.parametrize("task_id", MINIGRID)
def test_train_and_test_seeds_are_disjoint(task_id):
    task = make_task(task_id)
    assert not set(task.train_seeds) & set(task.test_seeds)


def test_route_completion_is_one_on_success_and_grows_along_the_expert_path():
    task = make_task("minigrid-fourroom")
    task.reset(seed=task.test_seeds[3])
    completions = []
    done = False
    while not done:
        _, _, terminated, truncated, info = task.step(task.expert(task.state()))
        completions.append(info["route_completion"])
        done = terminated or truncated
    assert completions[-1] == 1.0
    assert all(b >= a for a, b in zip(completions, completions[1:], strict=False))


def test_unknown_task_lists_the_known_ones():
    with pytest.raises(ValueError, match="unknown task 'minigrid-lava'.*minigrid-empty"):
        make_task("minigrid-lava")
    assert set(MINIGRID) <= set(task_ids())


@pytest.mark.parametrize(
    "action, message",
    [(7, "outside Discrete"), (-1, "outside Discrete"), (np.array([1, 2]), "shape"), ("left", "not an integer"),
     (1.5, "not an integer")],
)
def test_bad_actions_raise_errors_naming_the_problem(action, message):
    task = make_task("minigrid-empty")
    task.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        task.step(action)


def test_stepping_after_the_episode_ended_raises():
    task = make_task("minigrid-empty")
    task.reset(seed=0)
    done = False
    while not done:
        _, _, terminated, truncated, _ = task.step(task.expert(task.state()))
        done = terminated or truncated
    with pytest.raises(EpisodeOver, match="after the episode ended"):
        task.step(0)


def test_same_seed_gives_the_same_layout_and_observations():
    a, b = make_task("minigrid-tworoom"), make_task("minigrid-tworoom")
    oa, _ = a.reset(seed=42)
    ob, _ = b.reset(seed=42)
    np.testing.assert_array_equal(oa, ob)
    for action in (2, 0, 2, 5, 2):
        np.testing.assert_array_equal(a.step(action)[0], b.step(action)[0])
