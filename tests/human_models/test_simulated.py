"""The parametric simulated human: measured rates against ε, κ and delay; seeding; validation."""

import hashlib
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats
from scipy.stats import binomtest

from analysis import human_fit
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


# -- the imperfections of issues #30/#31, each recovered from the log ----------------------------------------
# SHA-256 of the steps.csv-shaped log of default-imperfection rollouts, computed on c5f2a0f (before they existed)
PINNED_LOGS = {
    "minigrid": ("minigrid-tworoom", {"epsilon": 0.2, "kappa": 0.3, "delay": 1, "release_after": 2}, "random", 400,
                 "3a65f1177efc9b1035bd4422e8d4f7a068fde381e9c8d70648e25237885be773"),
    "highway": ("highway", {"epsilon": 0.1, "kappa": 0.2, "profile": "keyboard"}, "biased", 150,
                "35894136b91738711c9b093afc44b67a8b73084c79583c0a43d9e18a87244867"),
}
DEFAULT_IMPERFECTIONS = {"action_noise": "none", "action_sigma": 0.0, "lapse_length": 1, "kappa_end": None,
                         "epsilon_end": None, "delay_end": None, "no_brake": False, "takeover_rule": "oracle",
                         "density_threshold": 0.05}


@pytest.mark.parametrize("case", sorted(PINNED_LOGS))
def test_new_parameters_at_their_defaults_leave_the_log_byte_identical(case):
    task, human, novice, steps, digest = PINNED_LOGS[case]
    explicit = {**human, **{k: v for k, v in DEFAULT_IMPERFECTIONS.items() if v is not None}}
    for params in (human, explicit):
        log = rollout_log(task, human=params, novice=novice, steps=steps, seed=3)
        assert hashlib.sha256(log.to_csv(index=False).encode()).hexdigest() == digest


@pytest.mark.parametrize("noise, sigma", [("gaussian", 0.05), ("gaussian", 0.2), ("teacher", 0.1)])
def test_noise_sigma_is_recovered_from_the_log(noise, sigma):
    # the novice is the expert, so a_h - a_n is the human's noise (a deterministic expert: teacher's std is sigma)
    log = rollout_log("highway", human={"action_noise": noise, "action_sigma": sigma}, novice="expert", steps=200,
                      seed=4)
    est = human_fit.noise_sigma(log)
    assert est.low <= sigma <= est.high and est.high - est.low < sigma / 2
    assert (log.filter(like="action_human_").abs() <= 1).all().all()  # clipped to the action space


class _GaussianExpert:
    """A stochastic expert: N(mean, std) with the mean partly outside [-1, 1] (unclipped)."""

    mean, std = np.array([0.3, 1.2]), np.array([0.1, 0.4])

    def distribution(self, state):
        return self.mean, self.std

    def __call__(self, state):
        return np.clip(self.mean, -1, 1).astype(np.float32)


class _NeverViolates:
    def __call__(self, state, action):
        return False

    def violating_action(self, state, rng):
        return None


def test_teacher_actions_are_draws_of_the_experts_own_gaussian_clipped():
    expert = _GaussianExpert()
    human = SimulatedHuman(expert, _NeverViolates(), action_noise="teacher", bounds=(-np.ones(2), np.ones(2)), seed=0)
    actions = np.array([human.act(None, np.zeros(2, np.float32), None).action for _ in range(4000)])
    assert stats.kstest((actions[:, 0] - 0.3) / 0.1, "norm").pvalue > 0.001  # axis 0 never reaches a bound
    # axis 1: N(1.2, 0.4) clipped at 1: the mass at the bound is P(X >= 1), the rest below it
    assert _inside_99(int((actions[:, 1] == 1).sum()), 4000, float(stats.norm.sf((1 - 1.2) / 0.4)))
    assert actions.max() <= 1 and actions.min() >= -1


def test_density_rule_takes_over_iff_the_unclipped_gaussian_density_is_below_the_threshold():
    expert = _GaussianExpert()  # density at the mean: 1 / (2 pi 0.1 0.4) = 3.98
    human = SimulatedHuman(expert, _NeverViolates(), takeover_rule="density", density_threshold=0.05,
                           bounds=(-np.ones(2), np.ones(2)), seed=0)
    rng = np.random.default_rng(1)
    for _ in range(300):
        a = rng.uniform(-1, 1, 2).astype(np.float32)
        z = (a - expert.mean) / expert.std
        density = math.exp(-0.5 * float(z @ z)) / (2 * math.pi * 0.1 * 0.4)
        assert human.act(None, a, None).intervene == (density < 0.05)  # afresh at every step
    # at the clipped mean (1.0) the density is evaluated around the unclipped 1.2
    assert not human.act(None, np.array([0.3, 1.0], np.float32), None).intervene


def test_the_density_rule_on_a_deterministic_expert_is_recovered_from_the_log():
    log = rollout_log("highway", human={"takeover_rule": "density", "action_sigma": 0.2}, novice="biased", steps=200,
                      seed=1)
    low, high = human_fit.density_threshold(log, sigma=0.2)
    assert low < 0.05 <= high  # one threshold reproduces every decision, and it is 0.05
    assert 0 < log.intervene.mean() < 1


@pytest.mark.parametrize("kappa, length", [(0.3, 1), (0.3, 5), (0.2, 10)])
def test_lapse_length_and_miss_rate_are_recovered_from_the_log(kappa, length):
    log = rollout_log("minigrid-tworoom", human={"kappa": kappa, "lapse_length": length}, steps=6000, seed=2)
    lapse, miss = human_fit.lapse_length(log), human_fit.miss_rate(log)
    expected = 1 / (1 - kappa) if length == 1 else length  # i.i.d. misses run 1/(1 - kappa) steps on average
    assert lapse.low <= expected <= lapse.high
    assert miss.low <= kappa <= miss.high


def test_lapses_make_misses_bursty_where_iid_misses_are_not():
    logs = {L: rollout_log("minigrid-tworoom", human={"kappa": 0.3, "lapse_length": L}, steps=3000, seed=5)
            for L in (1, 8)}
    assert human_fit.lapse_length(logs[8]).low > human_fit.lapse_length(logs[1]).high


def test_fatigue_ramps_of_kappa_and_epsilon_are_recovered_from_the_log():
    human = {"kappa": 0.05, "kappa_end": 0.5, "epsilon": 0.0, "epsilon_end": 0.4}
    log = rollout_log("minigrid-tworoom", human=human, steps=6000, seed=2)
    x, viol, on = human_fit.progress(log), log.violation_novice == 1, log.intervene == 1
    k0, k1 = human_fit.ramp(x[viol], (log.intervene[viol] == 0).to_numpy())
    e0, e1 = human_fit.ramp(x[on], log.violation_human[on].to_numpy())
    for est, value in ((k0, 0.05), (k1, 0.5), (e0, 0.0), (e1, 0.4)):
        assert est.low <= value <= est.high


def test_the_delays_fatigue_ramp_is_recovered_from_the_log():
    log = rollout_log("minigrid-tworoom", human={"delay": 0, "delay_end": 4}, steps=6000, seed=2)
    d = human_fit.delays(log)
    start, end = human_fit.ramp(human_fit.progress(log)[d.step], d.delay.to_numpy())
    assert round(start.value) == 0 and round(end.value) == 4  # the delay counts whole steps
    assert d.delay[d.step < 600].max() <= 1 and d.delay[d.step > 5400].min() >= 3


def test_no_brake_humans_never_brake_and_the_others_do():
    counts = {nb: human_fit.braking(rollout_log("highway", human={"no_brake": nb}, novice="biased", steps=200,
                                                seed=1), axis=1) for nb in (False, True)}
    assert counts[True] == (0, 200) and counts[False][0] > 20


def test_a_fatigued_lapsing_human_resumes_from_its_checkpoint_state_exactly():
    task = make_task("minigrid-tworoom")
    task.reset(seed=0)
    state = task.state()
    params = {"kappa": 0.1, "kappa_end": 0.6, "epsilon_end": 0.3, "delay_end": 2, "lapse_length": 4}

    def play(human, episodes):  # episodes of 40 steps; 'done' (6) always violates
        out = []
        for _ in range(episodes):
            human.reset()
            out += [tuple(map(int, (d.intervene, d.action))) for d in (human.act(None, 6, state) for _ in range(40))]
        return out

    whole = play(make_simulated_human(task, horizon=200, seed=0, **params), 5)
    first = make_simulated_human(task, horizon=200, seed=0, **params)
    head = play(first, 3)
    saved = json.loads(json.dumps(first.get_rng_state()))  # what a checkpoint between episodes stores
    second = make_simulated_human(task, horizon=200, seed=0, **params)
    second.set_rng_state(saved)
    assert second.clock.step == 120 and head + play(second, 2) == whole
