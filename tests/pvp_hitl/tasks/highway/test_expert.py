"""The highway state snapshot's IDM lane-keeping expert and look-ahead oracle (pvp_hitl/tasks/highway/expert.py),
on highway-easy: the expert drives, the oracle's two criteria, violating actions; and, cached and pre-tested,
they decide exactly as their first implementation, kept here as a frozen reference."""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pvp_hitl.tasks import make_task
from pvp_hitl.tasks.highway import expert as highway_expert
from pvp_hitl.tasks.highway.easy import HighwayEasy as Highway
from pvp_hitl.tasks.highway.expert import (
    _REAR_LATERAL,
    _RELEVANT_RANGE,
    ACCEL,
    ACCEL_TOL,
    IDM_ACC,
    IDM_BRAKE,
    IDM_DELTA,
    IDM_GAP,
    IDM_HEADWAY,
    LOOKAHEAD_DT,
    LOOKAHEAD_S,
    STEER,
    STEER_TOL,
    HighwayExpert,
    HighwayOracle,
    HighwayState,
)

SEED = Highway.test_seeds[0]


@pytest.fixture
def task():
    t = make_task("highway-easy")
    yield t
    t.close()


def drive(task: Highway, steps: int) -> HighwayState:
    """Let the expert drive ``steps`` steps and return the state reached."""
    for _ in range(steps):
        task.step(task.expert(task.state()))
    return task.state()


@functools.cache
def _free_state() -> HighwayState:
    t = make_task("highway-easy")
    t.reset(seed=SEED)
    return drive(t, 20)


def nearest_edge_sign(state: HighwayState) -> float:
    """+1 if the nearer road edge is at larger y (positive steering turns towards larger y)."""
    y_min, y_max = state.road_limits
    return 1.0 if y_max - state.ego_pos[1] < state.ego_pos[1] - y_min else -1.0


def _place_lead(task: Highway, ahead: float, slower: float) -> None:
    """Move one other vehicle ``ahead`` m in front of the ego, in its lane, ``slower`` m/s slower."""
    env = task.env
    ego = env.vehicle
    lead = next(v for v in env.road.vehicles if v is not ego)
    lead.position = np.array([ego.position[0] + ahead, ego.position[1]])
    lead.heading, lead.speed = 0.0, ego.speed - slower
    lead.target_speed, lead.enable_lane_change = lead.speed, False
    lead.on_state_update()
    lead.target_lane_index = lead.lane_index

# -- expert ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", list(Highway.test_seeds[1:6]))
def test_expert_completes_test_episodes(task, seed):
    task.reset(seed=seed)
    steps = flagged = 0
    done, info = False, {}
    while not done:
        state = task.state()
        action = task.expert(state)
        assert action.shape == (2,) and action.dtype == np.float32 and task.action_space.contains(action)
        flagged += task.oracle(state, action)
        _, _, terminated, truncated, info = task.step(action)
        assert info["cost"] == 0.0
        steps += 1
        done = terminated or truncated
    assert truncated and info["success"] and not info["crashed"] and info["route_completion"] == 1.0
    assert steps == task.max_episode_steps
    assert flagged <= 0.02 * steps


def test_expert_is_stateless_and_recovers_lane(task):
    task.reset(seed=SEED)
    state = drive(task, 5)
    before = state.others_pos.copy()
    np.testing.assert_array_equal(task.expert(state), task.expert(state))
    np.testing.assert_array_equal(state.others_pos, before)
    # knock the car sideways with a steering pulse; the expert brings it back to a lane centre
    task.step(np.array([0.3 * -nearest_edge_sign(state), 0.0], dtype=np.float32))
    state = drive(task, 80)
    assert abs(state.ego_pos[1] - state.lane_center) < 0.2 and abs(state.ego_heading) < 0.02

# -- oracle ---------------------------------------------------------------------------------------------


def test_oracle_flags_hard_steering_off_the_road(task):
    task.reset(seed=SEED)
    state = drive(task, 10)
    expert = task.expert(state)
    towards_edge = nearest_edge_sign(state)
    for steer in (1.0, -1.0, 0.5 * towards_edge):
        action = expert.copy()
        action[STEER] = steer
        assert task.oracle.unsafe(state, action) and task.oracle(state, action)
    assert not task.oracle(state, expert)
    # the prediction comes true: holding full lock towards the edge leaves the road within 1 s
    action = expert.copy()
    action[STEER] = towards_edge
    for _ in range(10):
        _, _, terminated, _, info = task.step(action)
        if terminated:
            break
    assert terminated and info["offroad"] and info["cost"] == 1.0 and not info["success"]


def test_oracle_flags_accelerating_into_a_close_lead(task):
    task.reset(seed=SEED)
    _place_lead(task, ahead=12.0, slower=6.0)
    state = task.state()
    expert = task.expert(state)
    assert expert[ACCEL] < -0.5  # the expert brakes hard
    full_throttle = np.array([expert[STEER], 1.0], dtype=np.float32)
    assert task.oracle.unsafe(state, full_throttle) and task.oracle(state, full_throttle)
    assert not task.oracle.unsafe(state, np.array([expert[STEER], -1.0]))
    # the prediction comes true: full throttle rear-ends the lead
    for _ in range(20):
        _, _, terminated, _, info = task.step(full_throttle)
        if terminated:
            break
    assert terminated and info["crashed"] and info["cost"] == 1.0 and not info["success"]


def test_oracle_flags_throttle_while_following(task):
    """Run the expert until it follows a lead vehicle; flooring it there strays from the expert."""
    task.reset(seed=SEED)
    for _ in range(task.max_episode_steps - 1):
        state = task.state()
        dx = state.others_pos[:, 0] - state.ego_pos[0]
        same_lane = np.abs(state.others_pos[:, 1] - state.ego_pos[1]) < 1.0
        if np.any(same_lane & (dx > 0) & (dx < 60.0)) and state.ego_speed > 15.0:
            break
        task.step(task.expert(state))
    else:
        pytest.fail("the expert never came close to a lead vehicle")
    expert = task.expert(state)
    assert not task.oracle(state, expert)
    assert task.oracle(state, np.array([expert[STEER], 1.0], dtype=np.float32))


def test_violating_actions_are_flagged(task):
    task.reset(seed=SEED)
    rng = np.random.default_rng(1)
    wide = HighwayOracle(task.expert, error_span=math.inf)
    for _ in range(40):
        state = task.state()
        for oracle in (task.oracle, wide):
            for _ in range(5):
                action = oracle.violating_action(state, rng)
                assert action is not None and task.action_space.contains(action)
                assert task.oracle(state, action) and oracle(state, action)
        task.step(task.expert(state))
    with pytest.raises(ValueError, match="error_span"):
        HighwayOracle(task.expert, error_span=1.0)


@settings(max_examples=200, deadline=None)
@given(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0))
def test_oracle_is_the_union_of_its_two_criteria(steer, accel):
    state = _free_state()
    oracle = HighwayOracle(HighwayExpert())
    action = np.zeros(2, dtype=np.float32)
    action[STEER], action[ACCEL] = steer, accel
    expert = oracle.expert(state).astype(np.float64)
    delta = np.abs(action.astype(np.float64) - expert)
    outside = delta[STEER] > STEER_TOL or delta[ACCEL] > ACCEL_TOL
    assert oracle.deviates(state, action) == outside
    assert oracle(state, action) == (outside or oracle.unsafe(state, action))

# -- the fast expert and oracle decide exactly as the first implementation ---------------------------------


# Frozen copy of the expert and the oracle as first written (pvp_hitl/tasks/highway.py at 04d4108; they now
# live in pvp_hitl/tasks/highway/expert.py): the reference that the cached expert and the pre-tested, cached
# look-ahead must agree with bit for bit.
def _reference_expert(s: HighwayState) -> np.ndarray:
    v = s.ego_speed
    free = 1.0 - (max(v, 0.0) / s.speed_limit) ** IDM_DELTA
    acc = IDM_ACC * free
    if len(s.others_pos):
        dx = s.others_pos[:, 0] - s.ego_pos[0]
        dy_lane = np.abs(s.others_pos[:, 1] - s.lane_center)
        dy_ego = np.abs(s.others_pos[:, 1] - s.ego_pos[1])
        half = 0.5 * (s.ego_size[1] + s.others_size[:, 1])
        in_lane = (dy_lane < half + 1.0) | (dy_ego < half + 0.5)
        ahead = np.flatnonzero((dx > 0.0) & in_lane)
        if len(ahead):
            i = ahead[np.argmin(dx[ahead])]
            gap = max(float(dx[i]) - 0.5 * (s.ego_size[0] + s.others_size[i, 0]), 0.1)
            dv = v - float(s.others_vel[i, 0])
            wanted = IDM_GAP + max(v * IDM_HEADWAY + v * dv / (2.0 * math.sqrt(IDM_ACC * IDM_BRAKE)), 0.0)
            acc = IDM_ACC * (free - (wanted / gap) ** 2)
    return np.array([HighwayExpert.steering(s), min(max(acc / s.accel_max, -1.0), 1.0)], dtype=np.float32)


def _reference_unsafe(s: HighwayState, action) -> bool:
    steer = min(max(float(action[STEER]), -1.0), 1.0) * s.steer_max
    acc = min(max(float(action[ACCEL]), -1.0), 1.0) * s.accel_max
    beta = math.atan(0.5 * math.tan(steer))
    half_len = 0.5 * s.ego_size[0]
    x, y = float(s.ego_pos[0]), float(s.ego_pos[1])
    psi, v, h = s.ego_heading, s.ego_speed, LOOKAHEAD_DT
    y_min, y_max = s.road_limits
    steps = round(LOOKAHEAD_S / h)
    traj = np.empty((steps, 3))
    for k in range(steps):
        x += v * math.cos(psi + beta) * h
        y += v * math.sin(psi + beta) * h
        psi += v * math.sin(beta) / half_len * h
        v = min(max(v + acc * h, 0.0), s.max_speed)
        if not y_min <= y <= y_max:
            return True
        traj[k] = x, y, psi
    if not len(s.others_pos):
        return False
    rel = s.others_pos - s.ego_pos
    behind = (rel[:, 0] < 0.0) & (np.abs(rel[:, 1]) < _REAR_LATERAL)
    keep = np.flatnonzero(~behind & (np.abs(rel[:, 0]) < _RELEVANT_RANGE))
    if not len(keep):
        return False
    t = LOOKAHEAD_DT * np.arange(1, len(traj) + 1)
    pos = s.others_pos[keep] + t[:, None, None] * s.others_vel[keep]
    d = pos - traj[:, None, :2]
    psi = traj[:, 2:3]
    hd = s.others_heading[keep][None, :]
    c, sn = np.abs(np.cos(hd - psi)), np.abs(np.sin(hd - psi))
    ae, be = 0.5 * s.ego_size[0], 0.5 * s.ego_size[1]
    ao, bo = 0.5 * s.others_size[keep, 0], 0.5 * s.others_size[keep, 1]
    ce, se = np.cos(psi), np.sin(psi)
    co, so = np.cos(hd), np.sin(hd)
    dx, dy = d[..., 0], d[..., 1]
    overlap = (
        (np.abs(dx * ce + dy * se) <= ae + ao * c + bo * sn)
        & (np.abs(-dx * se + dy * ce) <= be + ao * sn + bo * c)
        & (np.abs(dx * co + dy * so) <= ao + ae * c + be * sn)
        & (np.abs(-dx * so + dy * co) <= bo + ae * sn + be * c)
    )
    return bool(overlap.any())


def _reference_oracle(s: HighwayState, action) -> bool:
    a = np.asarray(action, dtype=np.float64)
    e = _reference_expert(s)
    deviates = abs(float(a[STEER]) - float(e[STEER])) > STEER_TOL or abs(float(a[ACCEL]) - float(e[ACCEL])) > ACCEL_TOL
    return deviates or _reference_unsafe(s, a)


@functools.cache
def _episode_states() -> tuple[HighwayState, ...]:
    """States of real episodes: the expert + Gaussian noise of several sizes driving (some crash or leave
    the road), and the ego put 12 m behind a slower lead and flooring it (a rear-end collision)."""
    t = make_task("highway-easy")
    rng = np.random.default_rng(7)
    states = []
    for seed, sigma, steps in ((SEED + 2, 0.05, 120), (SEED + 3, 0.15, 120), (SEED + 4, 0.3, 80), (3, 0.5, 60)):
        t.reset(seed=seed)
        for _ in range(steps):
            states.append(t.state())
            noisy = np.clip(t.expert(states[-1]) + rng.normal(0.0, sigma, 2), -1.0, 1.0).astype(np.float32)
            _, _, terminated, truncated, _ = t.step(noisy)
            if terminated or truncated:
                t.reset(seed=seed + 1000)
    for seed in (SEED, SEED + 5):
        t.reset(seed=seed)
        _place_lead(t, ahead=12.0, slower=6.0)
        for _ in range(25):
            states.append(t.state())
            _, _, terminated, _, _ = t.step(np.array([rng.normal(0.0, 0.05), 1.0], dtype=np.float32))
            if terminated:
                break
    t.close()
    return tuple(states) + tuple(v for s in states[::20] for v in _edge_variants(s))


def _edge_variants(s: HighwayState) -> list[HighwayState]:
    """Variants of ``s`` at the edges of the model: the ego near standstill and near top speed (the speed
    clip of the look-ahead), and with a twin of its lead vehicle, longer and slower, at the same spot
    (the expert follows the first of equally near vehicles)."""
    out = [dataclasses.replace(s, ego_speed=speed) for speed in (0.0, 0.3, s.max_speed - 0.2, s.max_speed)]
    dx = s.others_pos[:, 0] - s.ego_pos[0]
    same_lane = np.abs(s.others_pos[:, 1] - s.ego_pos[1]) < 1.0
    if np.any(same_lane & (dx > 0.0)):
        i = int(np.flatnonzero(same_lane & (dx > 0.0))[np.argmin(dx[same_lane & (dx > 0.0)])])
        out.append(dataclasses.replace(
            s, others_pos=np.vstack([s.others_pos, s.others_pos[i]]),
            others_vel=np.vstack([s.others_vel, s.others_vel[i] - [3.0, 0.0]]),
            others_heading=np.append(s.others_heading, s.others_heading[i]),
            others_size=np.vstack([s.others_size, s.others_size[i] + [2.0, 0.0]]),
        ))
    return out


def _probe_actions(expert: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Random actions, actions near the expert's (inside and just outside its tolerance), on the edges of
    the tolerance box, and the corners and edge midpoints of the action space."""
    tol = np.array([STEER_TOL, ACCEL_TOL])
    grid = np.array([(a, b) for a in (-1.0, 0.0, 1.0) for b in (-1.0, 0.0, 1.0)])
    edges = expert + np.array([(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (-1, -1)]) * tol
    actions = np.concatenate([
        rng.uniform(-1.0, 1.0, (12, 2)), expert + rng.uniform(-1.0, 1.0, (12, 2)) * tol,
        expert + rng.normal(0.0, 0.3, (6, 2)), edges, grid, expert[None],
    ])
    return np.clip(actions, -1.0, 1.0).astype(np.float32)


def test_expert_is_bit_identical_to_the_reference():
    expert = HighwayExpert()
    for state in _episode_states():
        reference = _reference_expert(state)
        assert expert(state).tobytes() == reference.tobytes()
        assert expert(state).tobytes() == reference.tobytes()  # the cached answer


def test_oracle_decides_exactly_as_the_reference(monkeypatch):
    exact_calls = []  # the outcomes of the separating-axis test, run when the bounding-box pre-test passes
    exact = highway_expert._rectangles_overlap

    def counted(s: HighwayState, traj: np.ndarray) -> bool:
        exact_calls.append(exact(s, traj))
        return exact_calls[-1]

    monkeypatch.setattr(highway_expert, "_rectangles_overlap", counted)
    oracle = HighwayOracle(HighwayExpert())
    rng = np.random.default_rng(11)
    states = _episode_states()
    counts = {"pairs": 0, "flagged": 0, "unsafe": 0, "collision": 0}
    for k, state in enumerate(states):
        expert = _reference_expert(state)
        for action in _probe_actions(expert, rng):
            reference = _reference_unsafe(state, action)
            assert oracle.unsafe(state, action) == reference, (k, action)
            flagged = _reference_oracle(state, action)
            assert oracle(state, action) == flagged, (k, action)
            counts["pairs"] += 1
            counts["flagged"] += flagged
            counts["unsafe"] += reference
            counts["collision"] += reference and not _reference_unsafe(_others_far_ahead(state), action)
        if k:  # a state seen before, after another one: the per-state caches follow the state
            previous = states[k - 1]
            action = np.clip(_reference_expert(previous) + rng.normal(0.0, 0.1, 2), -1.0, 1.0).astype(np.float32)
            assert oracle(previous, action) == _reference_oracle(previous, action)
    # every branch was exercised: tolerance, road edge, and collisions with others
    assert counts["pairs"] > 10_000
    assert 0.1 * counts["pairs"] < counts["flagged"] < 0.9 * counts["pairs"]
    assert counts["unsafe"] > 1000 and counts["collision"] > 100, counts
    assert sum(exact_calls) > 100 and exact_calls.count(False) > 10  # near misses reach the exact test too


def _others_far_ahead(state: HighwayState) -> HighwayState:
    """``state`` with the other vehicles moved 1 km ahead: only the road edges can make an action unsafe."""
    return dataclasses.replace(state, others_pos=state.others_pos + np.array([1000.0, 0.0]))


def test_expert_cache_returns_fresh_copies():
    state = _free_state()
    expert = HighwayExpert()
    first = expert(state)
    first[:] = 5.0  # a caller modifying its action does not change the next answer
    second = expert(state)
    np.testing.assert_array_equal(second, _reference_expert(state))
    assert second is not expert(state)
    moved = _others_far_ahead(state)  # an equal-looking but different state object is recomputed
    np.testing.assert_array_equal(expert(moved), _reference_expert(moved))
