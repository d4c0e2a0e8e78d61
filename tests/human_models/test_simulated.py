"""The parametric simulated human: measured rates against ε, κ and delay; seeding; validation."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import binomtest

from human_models import SimulatedHuman, make_simulated_human
from pvp_hitl import make_task
from pvp_hitl.envs.rollout import rollout_log


def _inside_99(successes: int, trials: int, p: float) -> bool:
    """p lies inside the exact 99% binomial (Clopper-Pearson) interval of successes/trials."""
    if trials == 0:
        return False
    ci = binomtest(successes, trials).proportion_ci(confidence_level=0.99)
    return ci.low <= p <= ci.high


@pytest.mark.parametrize("epsilon", [0.0, 0.1, 0.3])
def test_error_rate_in_control_matches_epsilon(epsilon):
    log = rollout_log("minigrid-tworoom", human={"epsilon": epsilon}, steps=8000, seed=1)
    in_control = log[log.intervene == 1]
    assert len(in_control) >= 5000
    assert _inside_99(int(in_control.violation_human.sum()), len(in_control), epsilon)


@pytest.mark.parametrize("kappa", [0.0, 0.2, 0.5])
def test_miss_rate_with_no_delay_matches_kappa(kappa):
    log = rollout_log("minigrid-tworoom", human={"kappa": kappa}, steps=8000, seed=2)
    violating = log[log.violation_novice == 1]
    assert len(violating) >= 5000
    assert _inside_99(int((violating.intervene == 0).sum()), len(violating), kappa)


def test_miss_rate_grows_with_delay():
    rates = []
    for delay in (0, 1, 3):
        log = rollout_log("minigrid-tworoom", human={"delay": delay}, steps=6000, seed=3)
        violating = log[log.violation_novice == 1]
        rates.append(float((violating.intervene == 0).mean()))
    assert rates[0] == 0.0
    assert rates[0] < rates[1] < rates[2]


def test_takeover_begins_delay_steps_after_the_triggering_violation():
    task = make_task("minigrid-empty")
    task.reset(seed=0)
    human = make_simulated_human(task, delay=2, seed=0)
    state = task.state()
    decisions = [human.act(None, 6, state).intervene for _ in range(4)]  # 'done' always violates
    assert decisions == [False, False, True, True]


def test_release_after_counts_consecutive_acceptable_proposals():
    task = make_task("minigrid-empty")
    task.reset(seed=0)
    state = task.state()
    good = task.expert(state)
    human = make_simulated_human(task, release_after=2, seed=0)
    seq = [6, good, good, good]
    assert [human.act(None, a, state).intervene for a in seq] == [True, True, False, False]


def _decisions(seed, **params):
    log = rollout_log("minigrid-empty", human={**params, "seed": seed}, steps=400, seed=7)
    return log[["intervene", "action_human"]].to_numpy().tolist()


def test_same_seed_identical_decisions_and_different_seeds_differ():
    params = {"epsilon": 0.3, "kappa": 0.3}
    assert _decisions(11, **params) == _decisions(11, **params)
    assert _decisions(11, **params) != _decisions(12, **params)


@settings(max_examples=25, deadline=None, derandomize=True)
@given(
    epsilon=st.floats(0, 1),
    kappa=st.floats(0, 1),
    delay=st.integers(0, 4),
    release_after=st.integers(1, 4),
    seed=st.integers(0, 2**16),
)
def test_invariants_hold_for_any_valid_parameters(epsilon, kappa, delay, release_after, seed):
    human = {"epsilon": epsilon, "kappa": kappa, "delay": delay, "release_after": release_after}
    log = rollout_log("minigrid-empty", human=human, steps=300, seed=seed)
    # the behaviour label is the label of the applied action
    expected = np.where(log.intervene == 1, log.violation_human, log.violation_novice)
    np.testing.assert_array_equal(log.violation_behavior, expected)
    # out of control, the human proposes the expert's action: never a violation
    assert not log[(log.intervene == 0)].violation_human.any()
    # a takeover starts exactly where intervention switches on inside an episode
    prev = log.groupby("episode").intervene.shift(fill_value=0)
    np.testing.assert_array_equal(log.takeover_start, (log.intervene == 1) & (prev == 0))
    if epsilon == 0:
        assert not log.violation_behavior[log.intervene == 1].any()
    if kappa == 0 and delay == 0 and epsilon == 0:
        assert not log.violation_behavior.any()  # a perfect human lets nothing through
    if kappa == 1:
        assert not log.intervene.any()


@pytest.mark.parametrize(
    "params, name",
    [({"epsilon": -0.1}, "epsilon"), ({"epsilon": 1.5}, "epsilon"), ({"epsilon": float("nan")}, "epsilon"),
     ({"kappa": 2}, "kappa"), ({"kappa": "0.1"}, "kappa"), ({"delay": -1}, "delay"), ({"delay": 1.5}, "delay"),
     ({"delay": True}, "delay"), ({"release_after": 0}, "release_after"), ({"profile": "joystick"}, "profile")],
)
def test_invalid_parameters_raise_errors_naming_them(params, name):
    task = make_task("minigrid-empty")
    with pytest.raises(ValueError, match=name):
        SimulatedHuman(task.expert, task.oracle, **params)


def test_profiles_are_refused_on_discrete_tasks_and_ids_are_refused():
    with pytest.raises(ValueError, match="discrete"):
        make_simulated_human(make_task("minigrid-empty"), profile="keyboard")
    with pytest.raises(TypeError, match="make_task"):
        make_simulated_human("minigrid-empty")
