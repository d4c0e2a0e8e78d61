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

OFFLINE = "PVP_HITL_METADRIVE_OFFLINE"


@pytest.fixture
def md(monkeypatch):
    """The metadrive module, with the offline mode on for every task made in the test."""
    module = pytest.importorskip("metadrive")
    monkeypatch.setenv(OFFLINE, "1")
    return module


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
    with pytest.raises(ImportError, match=message):
        task_class("metadrive")


def test_importing_the_library_does_not_import_metadrive():
    code = "import sys, pvp_hitl, pvp_hitl.tasks, human_models, analysis; assert 'metadrive' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


# -- declaration, expert, oracle ---------------------------------------------------------------------------
def test_spaces_seeds_and_info(task):
    assert task.id == "metadrive" and task.discrete is False and task.max_episode_steps == 1500
    assert task.action_space is task.action_space and task.observation_space is task.observation_space
    assert task.action_space == gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
    assert task.observation_space.shape == (259,) and task.observation_space.dtype == np.float32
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


def test_expert_drives_mostly_without_violations(task):
    task.reset(seed=task.test_seeds[1])
    start = task.state().position.copy()
    assert drive(task, 300) <= 3
    state = task.state()
    assert np.linalg.norm(state.position - start) > 100.0 and not task.episode_over
    np.testing.assert_array_equal(task.expert(state), task.expert(state))  # stateless, deterministic


def test_oracle_flags_a_hard_swerve_and_the_prediction_comes_true(task):
    task.reset(seed=task.test_seeds[1])
    drive(task, 80)
    state = task.state()
    expert = task.expert(state)
    assert task.oracle.tail_mass(state, expert) == pytest.approx(1.0) and not task.oracle(state, expert)
    for steer in (1.0, -1.0):
        assert task.oracle(state, np.array([steer, expert[1]], dtype=np.float32))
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


def test_the_task_floors_the_expert_steering_std_at_the_authors_simulated_human(task):
    from pvp_hitl.tasks.metadrive_expert import AUTHORS_STD

    task.reset(seed=task.test_seeds[2])
    drive(task, 30)
    state = task.state()
    mean, std = task.expert.distribution(state)
    assert std[0] < AUTHORS_STD[0]  # the shipped expert is far more certain in steering than the floor
    m = np.clip(mean, -1.0, 1.0)
    r95 = math.sqrt(2.0 * math.log(20.0))
    for k in (0.9, 1.1):
        a = m + np.array([k * r95 * AUTHORS_STD[0], 0.0])
        if abs(a[0]) <= 1.0:
            assert task.oracle.unlikely(state, a) == (k > 1.0)
    assert task.oracle.unlikely(state, m + np.array([0.0, 1.1 * r95 * std[1]]))  # throttle: the expert's own std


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
    report = check(tmp_path, incomplete="keep")
    assert report.discounted.holds_measured
