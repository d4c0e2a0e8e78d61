"""The MetaDrive task, in the offline mode: spaces, expert, oracle, a second simulator, shared control, training.

Needs the ``[metadrive]`` extra (skipped without it), except the test of the error without it.
"""

from __future__ import annotations

import math
import pickle
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

from pvp_hitl.tasks import make_task, task_class


@pytest.fixture
def task(md):
    t = make_task("metadrive")
    yield t
    t.close()


def drive(task, steps: int) -> int:
    """Let the expert drive ``steps`` steps; return how many of its actions the oracle flagged."""
    flagged = 0
    for _ in range(steps):
        state = task.state()
        action = task.expert(state)
        flagged += task.oracle(state, action)
        task.step(action)
    return flagged


def toward_nearer_edge(state) -> float:
    """The steering sign that heads for the nearer road edge (positive steering turns towards the left edge)."""
    rel = state.position - state.road_points
    j = int(np.argmin((rel**2).sum(axis=1)))
    lat = float(rel[j] @ state.road_normals[j])
    return 1.0 if lat - state.road_left[j] < state.road_right[j] - lat else -1.0


# -- the extra ---------------------------------------------------------------------------------------------
def test_without_the_extra_the_task_names_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "metadrive", None)  # import metadrive raises ImportError
    monkeypatch.delitem(sys.modules, "pvp_hitl.tasks.metadrive", raising=False)
    message = r"task 'metadrive' needs the metadrive extra: pip install 'pvp-hitl\[metadrive\]'"
    with pytest.raises(ValueError, match=message):  # task_class's error, naming the extra
        task_class("metadrive")


def test_importing_the_library_does_not_import_metadrive():
    code = "import sys, pvp_hitl, pvp_hitl.tasks, human_models, analysis; assert 'metadrive' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


# -- declaration, expert, oracle ---------------------------------------------------------------------------
def test_spaces_seeds_and_info(task):
    assert task.id == "metadrive" and task.discrete is False and task.max_episode_steps == 1500
    assert task.action_space is task.action_space and task.observation_space is task.observation_space
    assert task.action_space == gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
    assert task.observation_space.shape == (257,) and task.observation_space.dtype == np.float32
    assert len(task.train_seeds) == len(task.test_seeds) == 50 and task.train_seeds[0] == 100
    assert not set(task.train_seeds) & set(task.test_seeds)
    obs, info = task.reset(seed=task.test_seeds[1])
    assert obs.dtype == np.float32 and task.observation_space.contains(obs)
    assert info["cost"] == 0.0 and info["success"] is False
    state = task.state()
    np.testing.assert_array_equal(state.obs, obs)
    assert state.expert_obs.shape == (275,) and pickle.loads(pickle.dumps(state)).speed == state.speed
    obs, reward, terminated, truncated, info = task.step(task.expert(state))
    assert task.observation_space.contains(obs) and isinstance(reward, float) and not (terminated or truncated)
    assert {"cost", "success", "route_completion", "crash", "out_of_road"} <= info.keys()

    from pvp_hitl.tasks.metadrive import MetaDrive, assets_present

    if not assets_present():
        with pytest.raises(ValueError, match="assets"):
            MetaDrive(render_mode="rgb_array")


def test_the_novice_does_not_see_its_previous_action_unless_asked(task):
    from pvp_hitl.tasks.metadrive import LAST_ACTION

    full = make_task("metadrive", last_action=True)  # a second simulator: runs in a child process
    try:
        assert full.observation_space.shape == (259,)
        action = np.array([0.3, 0.7], dtype=np.float32)
        for t in (task, full):
            t.reset(seed=task.test_seeds[0])
        obs, full_obs = task.step(action)[0], full.step(action)[0]
        np.testing.assert_allclose(full_obs[list(LAST_ACTION)], (action + 1) / 2, atol=1e-6)  # what is left out
        np.testing.assert_array_equal(obs, np.delete(full_obs, LAST_ACTION))
        np.testing.assert_array_equal(task.state().obs, obs)
    finally:
        full.close()
    with pytest.raises(ValueError, match="last_action must be True or False, got 'yes'"):
        make_task("metadrive", last_action="yes")


def test_expert_drives_mostly_without_violations(task):
    task.reset(seed=task.test_seeds[1])
    start = task.state().position.copy()
    assert drive(task, 300) <= 3
    state = task.state()
    assert np.linalg.norm(state.position - start) > 100.0 and not task.episode_over
    np.testing.assert_array_equal(task.expert(state), task.expert(state))  # stateless, deterministic


def test_oracle_flags_a_hard_swerve_and_the_prediction_comes_true(task):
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


def test_the_likelihood_rule_is_the_95_percent_ellipse(task):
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


def test_the_ppo_oracle_floors_the_expert_steering_std_at_the_authors_simulated_human(task):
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


def test_the_teacher_is_guarded_idm_and_its_ellipse_has_the_fixed_std(task):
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


# -- simulators, shared control, training ----------------------------------------------------------------
def test_a_second_task_runs_its_simulator_in_a_child_process_with_the_same_results(task):
    other = make_task("metadrive")
    try:
        assert task.in_process and not other.in_process
        traces = []
        for t in (task, other):
            obs, _ = t.reset(seed=task.test_seeds[4])
            trace = [obs]
            for _ in range(15):
                obs, *_ = t.step(t.expert(t.state()))
                trace.append(obs)
            traces.append(np.stack(trace))
        np.testing.assert_array_equal(traces[0], traces[1])
        with pytest.raises(ValueError, match="process"):
            make_task("metadrive", process="thread")
    finally:
        other.close()


def test_an_evaluation_builds_no_state_and_plays_the_episodes_of_shared_control_without_a_human(md):
    from human_models import NoHuman
    from pvp_hitl.envs.novice_env import NoviceEnv
    from pvp_hitl.run.evaluation import evaluate

    def policy(obs):  # steer towards the side with more room, from the observation
        return np.array([np.clip(4.0 * (obs[0] - obs[1]), -1.0, 1.0), 0.6], dtype=np.float32)

    def forbidden():
        raise AssertionError("an evaluation step asked for a state snapshot (IDM, road, others)")

    # two fresh simulators: Bullet replays a scene bit-identically only with the same history
    task, shared = make_task("metadrive", horizon=60), make_task("metadrive", horizon=60, process="subprocess")
    try:
        task.state = forbidden
        scores = evaluate(task, policy, 2, "val")
        env = NoviceEnv(shared, NoHuman(), seeds="val")  # shared control builds a state on every step
        returns, costs, completions = [], [], []
        for seed in shared.val_seeds[:2]:
            obs, _ = env.reset(options={"task_seed": seed})
            ret = cost = 0.0
            done = False
            while not done:
                obs, _, terminated, truncated, info = env.step(policy(obs))
                ret, cost, done = ret + info["reward"], cost + info["cost"], terminated or truncated
            returns.append(ret)
            costs.append(cost)
            completions.append(info["route_completion"])
        assert scores["episodic_return"] == np.mean(returns) and scores["episodic_cost"] == np.mean(costs)
        assert scores["route_completion"] == np.mean(completions) and 0.0 < scores["route_completion"]
    finally:
        task.close()
        shared.close()


def test_passes_the_pettingzoo_api_test(md):
    from pettingzoo.test import api_test

    from pvp_hitl import make_shared_env

    env = make_shared_env("metadrive")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            api_test(env, num_cycles=40, verbose_progress=False)
    finally:
        env.close()


def test_a_short_pvp_run_writes_its_summary(md, tmp_path):
    from analysis.bound import check
    from pvp_hitl.config import RunConfig
    from pvp_hitl.run.trainer import train
    from pvp_hitl.tasks.metadrive import MetaDrive

    class ShortMetaDrive(MetaDrive):  # the trainer makes its evaluation task as type(task)()
        def __init__(self, **kwargs):
            super().__init__(horizon=200, **kwargs)

    cfg = RunConfig.from_dict({"task": "metadrive", "algo": "pvp", "steps": 100, "seed": 0,
                               "eval": {"every": 0, "episodes": 1}, "run": {"progress": False}})
    summary = train(cfg, tmp_path, task=ShortMetaDrive())
    assert (tmp_path / "summary.json").exists() and summary["total_steps"] == 100
    assert summary["human_steps"] > 0 and summary["final_eval"] is not None
    import pandas as pd

    steps = pd.read_csv(tmp_path / "steps.csv", usecols=["episode", "cost"])
    hit = steps["cost"] > 0
    onsets = hit & ~(hit.shift(1, fill_value=False) & (steps["episode"] == steps["episode"].shift(1)))
    assert summary["crash_events"] == int(onsets.sum()) and summary["total_safety_cost"] == float(steps["cost"].sum())
    report = check(tmp_path, incomplete="keep")
    assert report.verdict in ("holds", "violated", "inconclusive")
    errors = [e for per_weighting in report.identities.values() if isinstance(per_weighting, dict)
              for e in per_weighting.values() if isinstance(e, float)]
    assert errors and all(not abs(e) > 1e-9 for e in errors)  # the estimator identities hold (NaN: undefined)


# -- the look-ahead model and the teacher's guard, on hand-made snapshots (no simulator) ----------------------
def snapshot(others=(), prior=(0.0, 0.5), speed=8.0):
    from pvp_hitl.tasks.metadrive.expert import MetaDriveState

    return MetaDriveState(
        obs=np.zeros(259, np.float32), expert_obs=np.zeros(275, np.float32), position=np.zeros(2), heading=0.0,
        speed=speed, size=(4.515, 1.852), wheelbase=2.5, max_steer=math.radians(40.0), max_speed=22.0,
        road_points=np.zeros((0, 2)), road_normals=np.zeros((0, 2)), road_left=np.zeros(0), road_right=np.zeros(0),
        others=np.array(others, dtype=np.float64).reshape(-1, 7), prior_action=np.array(prior))


def test_rollout_holds_speed_and_heading_at_zero_input():
    from pvp_hitl.tasks.metadrive.planner import DT, rollout

    poses = rollout(snapshot(), (0.0, 0.0), 10)
    np.testing.assert_allclose(poses[:, 0], 8.0 * DT * np.arange(1, 11))
    np.testing.assert_allclose(poses[:, 1:], 0.0, atol=1e-12)
    assert rollout(snapshot(), (0.5, 0.0), 10)[-1, 2] > 0.0  # positive steering turns left


def _inside(points, centre, heading, half_len, half_wid):
    d = points - centre
    c, s = math.cos(heading), math.sin(heading)
    return (np.abs(d @ [c, s]) <= half_len) & (np.abs(d @ [-s, c]) <= half_wid)


def test_the_contact_test_agrees_with_a_sampled_overlap_of_the_two_boxes():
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


def test_the_guard_brakes_for_a_stopped_car_ahead_and_keeps_idm_otherwise():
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


def test_a_pinned_teacher_steers_around_the_stopped_car_instead_of_waiting_forever():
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


def test_the_oracle_flags_driving_on_into_the_stopped_car_but_never_the_teacher():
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


def test_the_authors_simulated_human_on_the_ppo_teacher_takes_over_by_density_and_samples_the_teacher(md):
    """takeover_rule density + action_noise teacher (pvp4real's FakeHumanEnv) with the shipped PPO expert: each
    step's takeover is the expert's Gaussian density at a_n, unclipped mean and raw std, below 0.05; a_h is a draw
    of that Gaussian."""
    from human_models.actions import log_density
    from pvp_hitl.envs.novice_env import make_novice_env

    env = make_novice_env("metadrive", {"takeover_rule": "density", "action_noise": "teacher"}, seed=0,
                          teacher="ppo")
    env.reset(seed=0)
    rng, z, took = np.random.default_rng(0), [], 0
    for _ in range(40):
        mean, std = env.task.expert.distribution(env.state)
        a_n = np.clip(mean + rng.normal(0, 1, 2) * np.array([0.03, 0.5]), -1, 1).astype(np.float32)
        expected = log_density(a_n, np.asarray(mean, float), np.asarray(std, float)) < math.log(0.05)
        _, _, terminated, truncated, rec = env.step(a_n)
        assert rec["intervene"] == expected
        took += expected
        inside = np.abs(rec["action_human"]) < 1
        z += list(((rec["action_human"] - mean) / std)[inside])
        if terminated or truncated:
            env.reset()
    env.close()
    assert 0 < took < 40 and abs(np.mean(z)) < 0.6 and 0.6 < np.std(z) < 1.5
