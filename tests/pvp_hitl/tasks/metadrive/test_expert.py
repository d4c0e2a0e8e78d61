"""The MetaDrive expert and violation oracle (pvp_hitl/tasks/metadrive/expert.py): the teacher drives, the 95 %
ellipse, the std floor, a predicted accident, violating actions; on the live task (offline) and on hand-made
snapshots."""

from __future__ import annotations

import math

import numpy as np
import pytest


def toward_nearer_edge(state) -> float:
    """The steering sign that heads for the nearer road edge (positive steering turns towards the left edge)."""
    rel = state.position - state.road_points
    j = int(np.argmin((rel**2).sum(axis=1)))
    lat = float(rel[j] @ state.road_normals[j])
    return 1.0 if lat - state.road_left[j] < state.road_right[j] - lat else -1.0


def test_expert_drives_mostly_without_violations(task, drive):
    task.reset(seed=task.test_seeds[1])
    start = task.state().position.copy()
    assert drive(task, 300) <= 3
    state = task.state()
    assert np.linalg.norm(state.position - start) > 100.0 and not task.episode_over
    np.testing.assert_array_equal(task.expert(state), task.expert(state))  # stateless, deterministic


def test_oracle_flags_a_hard_swerve_and_the_prediction_comes_true(task, drive):
    task.reset(seed=task.test_seeds[1])
    drive(task, 40)
    for _ in range(200):  # on to a state where the teacher's own action is predicted safe (not mid-turn)
        state = task.state()
        expert = task.expert(state)
        if abs(expert[0]) < 0.3 and not task.oracle.predicts_accident(state, expert) and state.speed > 3.0:
            break
        task.step(expert)
    assert task.oracle.tail_mass(state, expert) == pytest.approx(1.0) and not task.oracle(state, expert)
    far = -1.0 if expert[0] > 0 else 1.0  # full lock away from the teacher's steering: > 7 std off
    assert task.oracle(state, np.array([far, expert[1]], dtype=np.float32))
    edge = toward_nearer_edge(state)
    swerve = np.array([edge, 0.5], dtype=np.float32)
    assert task.oracle.predicts_accident(state, swerve) and task.oracle.unsafe(state, swerve)
    for _ in range(20):
        _, _, terminated, _, info = task.step(swerve)
        if terminated:
            break
    assert terminated and info["out_of_road"] and info["cost"] == 1.0 and not info["success"]


def test_the_likelihood_rule_is_the_95_percent_ellipse(task, drive):
    task.reset(seed=task.test_seeds[2])
    drive(task, 30)
    state = task.state()
    oracle = type(task.oracle)(task.expert)  # the raw expert std, no floor
    mean, std = task.expert.distribution(state)
    m = np.clip(mean, -1.0, 1.0)
    r95 = math.sqrt(2.0 * math.log(20.0))
    assert oracle.radius == pytest.approx(r95)
    for k in (0.9, 1.1):
        a = (m + np.array([k * r95 * std[0], 0.0])).astype(np.float64)
        assert oracle.tail_mass(state, a) == pytest.approx(math.exp(-0.5 * (k * r95) ** 2), rel=1e-6)
        assert oracle.unlikely(state, a) == (k > 1.0)
    wide = type(oracle)(task.expert, std_floor=1.0)
    assert not wide.unlikely(state, m + np.array([0.5, 0.0]))
    for bad in ({"confidence": 1.0}, {"std_floor": -0.1}, {"error_span": 1.0}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            type(oracle)(task.expert, **bad)


def test_the_ppo_oracle_floors_the_expert_steering_std_at_the_authors_simulated_human(task, drive):
    from pvp_hitl.tasks.metadrive.expert import AUTHORS_STD, DEFAULT_STD_FLOOR, MetaDriveOracle

    task.reset(seed=task.test_seeds[2])
    drive(task, 30)
    state = task.state()
    oracle = MetaDriveOracle(task.prior, std_floor=DEFAULT_STD_FLOOR)  # what teacher="ppo" builds
    mean, std = task.prior.distribution(state)
    assert std[0] < AUTHORS_STD[0]  # the shipped expert is far more certain in steering than the floor
    m = np.clip(mean, -1.0, 1.0)
    r95 = math.sqrt(2.0 * math.log(20.0))
    for k in (0.9, 1.1):
        a = m + np.array([k * r95 * AUTHORS_STD[0], 0.0])
        if abs(a[0]) <= 1.0:
            assert oracle.unlikely(state, a) == (k > 1.0)
    assert oracle.unlikely(state, m + np.array([0.0, 1.1 * r95 * std[1]]))  # throttle: the expert's own std


def test_violating_actions_are_flagged(task):
    task.reset(seed=task.test_seeds[3])
    rng = np.random.default_rng(0)
    wide = type(task.oracle)(task.expert, std_floor=task.oracle.std_floor, error_span=math.inf)
    raw = type(task.oracle)(task.expert)
    for _ in range(15):
        state = task.state()
        for oracle in (task.oracle, wide, raw):
            a = oracle.violating_action(state, rng)
            assert a is not None and task.action_space.contains(a) and oracle(state, a)
        task.step(task.expert(state))


def test_the_oracle_flags_driving_on_into_the_stopped_car_but_never_the_teacher(snapshot):
    from pvp_hitl.tasks.metadrive.expert import MetaDriveOracle
    from pvp_hitl.tasks.metadrive.planner import GuardedTeacher

    oracle = MetaDriveOracle(GuardedTeacher())
    state = snapshot([[12.0, 0.0, 0.0, 0.0, 0.0, 2.3, 0.95]])
    teacher = oracle.expert(state)
    assert not oracle(state, teacher) and not oracle.predicts_accident(state, teacher)
    on = np.array([0.0, teacher[1] + 0.5])  # inside the ellipse (2.2 std), but on into the car
    assert not oracle.unlikely(state, on) and oracle.unsafe(state, on) and oracle(state, on)
    free = snapshot()
    assert not oracle.unsafe(free, np.array([0.0, 1.0]))
