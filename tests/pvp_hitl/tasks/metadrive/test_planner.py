"""The look-ahead model and the guarded IDM teacher (pvp_hitl/tasks/metadrive/planner.py): the bicycle roll-out,
the box contact test, the guard and the escape, on hand-made snapshots; the task's default teacher."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pvp_hitl.tasks import make_task


def test_rollout_holds_speed_and_heading_at_zero_input(snapshot):
    from pvp_hitl.tasks.metadrive.planner import DT, rollout

    poses = rollout(snapshot(), (0.0, 0.0), 10)
    np.testing.assert_allclose(poses[:, 0], 8.0 * DT * np.arange(1, 11))
    np.testing.assert_allclose(poses[:, 1:], 0.0, atol=1e-12)
    assert rollout(snapshot(), (0.5, 0.0), 10)[-1, 2] > 0.0  # positive steering turns left


def _inside(points, centre, heading, half_len, half_wid):
    d = points - centre
    c, s = math.cos(heading), math.sin(heading)
    return (np.abs(d @ [c, s]) <= half_len) & (np.abs(d @ [-s, c]) <= half_wid)


def test_the_contact_test_agrees_with_a_sampled_overlap_of_the_two_boxes(snapshot):
    from pvp_hitl.tasks.metadrive.planner import contacts

    rng = np.random.default_rng(0)
    u, v = np.meshgrid(np.linspace(-1, 1, 41), np.linspace(-1, 1, 41))
    grid = np.stack([u.ravel(), v.ravel()], axis=1)
    seen = {True: 0, False: 0}
    for _ in range(300):
        pose = np.array([[*rng.uniform(-4, 4, 2), rng.uniform(-np.pi, np.pi)]])
        other = [*rng.uniform(-4, 4, 2), rng.uniform(-np.pi, np.pi), 0.0, 0.0, *rng.uniform(0.1, 2.5, 2)]
        state = snapshot([other])
        hit = bool(contacts(state, pose, 0.0)[0])
        seen[hit] += 1
        grow = 0.05 if hit else -0.05  # a sampled test on a slightly grown (shrunk) ego box must agree
        hl, hw = 0.5 * state.size[0] + grow, 0.5 * state.size[1] + grow
        c, s = math.cos(pose[0, 2]), math.sin(pose[0, 2])
        pts = pose[0, :2] + (grid * [hl, hw]) @ np.array([[c, s], [-s, c]])
        assert _inside(pts, np.array(other[:2]), other[2], other[5], other[6]).any() == hit
    assert min(seen.values()) > 30  # both outcomes were exercised


def test_the_guard_brakes_for_a_stopped_car_ahead_and_keeps_idm_otherwise(snapshot):
    from pvp_hitl.tasks.metadrive.planner import GuardedTeacher

    teacher = GuardedTeacher()
    stopped = [12.0, 0.0, 0.0, 0.0, 0.0, 2.3, 0.95]
    action, guarded = teacher.plan(snapshot([stopped]))
    np.testing.assert_allclose(action, [0.0, -0.6], atol=1e-6)  # the gentlest throttle that stops in time
    assert guarded
    for others in ([], [[40.0, 0.0, 0.0, 0.0, 0.0, 2.3, 0.95]], [[12.0, 0.0, 0.0, 8.0, 0.0, 2.3, 0.95]]):
        action, guarded = teacher.plan(snapshot(others))  # far away, or ahead at the same speed
        np.testing.assert_allclose(action, [0.0, 0.5], atol=1e-6)
        assert not guarded
    unguarded = GuardedTeacher(guard=False)
    np.testing.assert_allclose(unguarded(snapshot([stopped])), [0.0, 0.5], atol=1e-6)


def test_a_pinned_teacher_steers_around_the_stopped_car_instead_of_waiting_forever(snapshot):
    from pvp_hitl.tasks.metadrive.planner import ESCAPE_THROTTLE, GUARD_MARGIN, GuardedTeacher, contacts, rollout

    teacher = GuardedTeacher()
    close = [7.0, 0.0, 0.0, 0.0, 0.0, 2.3, 0.95]  # a broken-down car 2.4 m ahead of the stopped ego's nose
    pinned = snapshot([close], prior=(0.0, 1.0), speed=0.0)
    action, guarded = teacher.plan(pinned)
    assert guarded and action[1] == ESCAPE_THROTTLE and abs(action[0]) > 0.0
    assert not contacts(pinned, rollout(pinned, action, teacher.steps), GUARD_MARGIN).any()
    waits, _ = GuardedTeacher(escape=False).plan(pinned)  # the guard alone stands still in front of it
    assert waits[1] <= 0.0
    queue = snapshot([close], prior=(0.0, -0.2), speed=0.0)  # IDM itself waits (a queue): no escape
    assert teacher.plan(queue)[0][1] <= 0.0
    moving = snapshot([[12.0, 0.0, 0.0, 0.0, 0.0, 2.3, 0.95]], prior=(0.0, 0.5), speed=8.0)
    np.testing.assert_allclose(teacher.plan(moving)[0], [0.0, -0.6], atol=1e-6)  # at speed it brakes, as before
    barrier = [4.2, 0.0, 0.0, 0.0, 0.0, 0.5, 10.0]  # across the whole road 1.4 m ahead: no way round, it waits
    assert teacher.plan(snapshot([barrier], prior=(0.0, 1.0), speed=0.0))[0][1] <= 0.0


def test_the_teacher_is_guarded_idm_and_its_ellipse_has_the_fixed_std(task, drive):
    from pvp_hitl.tasks.metadrive.planner import TEACHER_STD, GuardedTeacher

    assert isinstance(task.expert, GuardedTeacher) and task.expert.guard and task.teacher == "idm-guard"
    task.reset(seed=task.test_seeds[5])
    drive(task, 20)
    state = task.state()
    action = task.expert(state)
    assert state.prior_action.shape == (2,) and state.others.shape[1] == 7
    mean, std = task.expert.distribution(state)
    np.testing.assert_array_equal(mean, action)
    np.testing.assert_array_equal(std, TEACHER_STD)
    r95 = math.sqrt(2.0 * math.log(20.0))
    assert not task.oracle.unlikely(state, action + np.array([0.0, 0.9 * r95 * TEACHER_STD[1]]))
    assert task.oracle.unlikely(state, action + np.array([0.0, 1.1 * r95 * TEACHER_STD[1]]))
    with pytest.raises(ValueError, match="teacher"):
        make_task("metadrive", teacher="human")
