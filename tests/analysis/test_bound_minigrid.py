"""The bound on logs of the real simulated human (human_models.SimulatedHuman), via rollout_log.

``pvp_hitl.envs.rollout.rollout_log`` rolls out a fixed novice with the simulated human and returns
a steps.csv-shaped DataFrame. With delay 0 the human satisfies the paper's assumptions: each violating
proposal is missed with probability κ, so the joint rate E[(1 − I) C(s, a_n)] of Assumption D.2 is at
most κ (the conditional miss probability bounds the joint rate from above), and each action in
control violates with probability ε (MiniGrid and highway always have a violating action; highway's
expert is never flagged without a profile).

False alarms. The tests run the checks at CONFIDENCE = 0.999, so a human that meets its parameters
is called ``violated`` with probability at most about 0.001 per log; most examples are strictly
inside the bound (E[(1 − I) C_n] < κ when the novice does not always violate), and only κ = 0 sits
at the boundary. With derandomized hypothesis the examples are fixed, so the suite is deterministic;
over the ~30 boundary-or-inside examples here the chance that one of them is a false alarm is ≲ 3 %,
which is what a new seed or a changed example would risk.
"""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st

import human_models.simulated as simulated
from analysis.bound import check
from analysis.runs import STEP_COLUMNS, validate_steps
from analysis.verdicts import VIOLATED
from pvp_hitl.envs.rollout import rollout_log
from pvp_hitl.tasks import make_task

CONFIDENCE = 0.999
RESAMPLES = 2000
MINIGRID = ("minigrid-empty", "minigrid-tworoom", "minigrid-fourroom")
TASKS = (*MINIGRID, "highway")
STEPS = {"minigrid-empty": 1500, "minigrid-tworoom": 2000, "minigrid-fourroom": 2500, "highway": 900}
SETTINGS = dict(deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])


def log_of(task_id, human, *, novice="random", seed=0, steps=None):
    """A rollout log; highway runs 3-second episodes (30 steps) to get enough episodes quickly. The task's
    time limit goes with it (``attrs["horizon"]``): the range of the bound's tests."""
    task = make_task(task_id, duration=3) if task_id.startswith("highway") else make_task(task_id)
    df = rollout_log(task, human=human, novice=novice, steps=steps or STEPS[task_id], seed=seed)
    df = validate_steps(df, required=STEP_COLUMNS, source="rollout_log")
    df.attrs["horizon"] = task.max_episode_steps
    return df


def tight(df, gamma, epsilon, kappa, **kw):
    return check(df, gamma=gamma, epsilon=epsilon, kappa=kappa, confidence=CONFIDENCE, n_resamples=RESAMPLES,
                 horizon=df.attrs.get("horizon"), **kw)


@settings(max_examples=16, **SETTINGS)
@given(task=st.sampled_from(TASKS), epsilon=st.floats(0.0, 0.4), kappa=st.floats(0.0, 0.5),
       release_after=st.integers(1, 4), gamma=st.floats(0.9, 0.999), novice=st.sampled_from(["random", "biased"]),
       seed=st.integers(0, 2**16))
def test_tight_check_is_not_violated_at_delay_0(task, epsilon, kappa, release_after, gamma, novice, seed):
    human = {"epsilon": epsilon, "kappa": kappa, "delay": 0, "release_after": release_after}
    rep = tight(log_of(task, human, novice=novice, seed=seed), gamma, epsilon, kappa)
    event(f"{task}: {rep.verdict}")
    assert rep.n_episodes >= 10
    assert rep.verdict != VIOLATED, (rep.tight.margin, rep.effective)
    # with delay 0 a violating proposal goes through only when missed: P(I=0 | Cn=1) estimates kappa
    assert rep.identities["S = W (kappa_hat + epsilon_hat psi)"]["discounted"] < 1e-9


@settings(max_examples=10, **SETTINGS)
@given(task=st.sampled_from(TASKS), delay=st.integers(1, 4), epsilon=st.floats(0.0, 0.3),
       release_after=st.integers(1, 3), gamma=st.floats(0.9, 0.999), seed=st.integers(0, 2**16))
def test_delay_at_kappa_0_with_a_violating_novice_is_violated_and_blamed_on_kappa(task, delay, epsilon,
                                                                                 release_after, gamma, seed):
    """The triggering step of every takeover is let through: the joint miss rate is above kappa = 0."""
    human = {"epsilon": epsilon, "kappa": 0.0, "delay": delay, "release_after": release_after}
    rep = tight(log_of(task, human, seed=seed), gamma, epsilon, 0.0, delay=delay)
    assert rep.effective["kappa_hat"].value > 0
    assert rep.verdict == VIOLATED, (rep.tight.margin, rep.effective)
    assert "kappa" in rep.tight.extra["attributed_to"]
    assert rep.tight.extra["likely_cause"].startswith("reaction delay")


@settings(max_examples=10, **SETTINGS)
@example(task="minigrid-fourroom", delay=4, kappa=0.9, epsilon=0.3, gamma=0.95, seed=2)  # joint 0.76: below by 0.14
@given(task=st.sampled_from(MINIGRID), delay=st.integers(1, 4), kappa=st.floats(0.05, 0.95),
       epsilon=st.floats(0.0, 0.3), gamma=st.floats(0.9, 0.999), seed=st.integers(0, 2**16))
def test_delay_is_violated_whenever_it_pushes_the_joint_miss_rate_above_kappa(task, delay, kappa, epsilon,
                                                                             gamma, seed):
    """The joint rate E_w[(1 - I) C_n] is measured on an independent log 2x as long (the reference).

    Where the reference puts it above kappa by 0.1, the check must say violated; where below by 0.1,
    it must not; in between no assertion (the power of one log is not enough there). The reference's
    0.999 interval on its joint rate is at most +-0.025 wide on these tasks (+-0.017 at 4x): far inside
    the 0.1 margin, so the reference puts a log on the wrong side of it with probability < 0.001."""
    human = {"epsilon": epsilon, "kappa": kappa, "delay": delay}
    ref = tight(log_of(task, human, seed=seed + 1, steps=2 * STEPS[task]), gamma, epsilon, kappa)
    joint = ref.effective["kappa_hat"].value
    rep = tight(log_of(task, human, seed=seed), gamma, epsilon, kappa)
    event("above kappa + 0.1" if joint > kappa + 0.1 else "below kappa - 0.1" if joint < kappa - 0.1 else "near")
    if joint > kappa + 0.1:
        assert rep.verdict == VIOLATED, (joint, kappa, rep.tight.margin)
    elif joint < kappa - 0.1:
        assert rep.verdict != VIOLATED, (joint, kappa, rep.tight.margin)


def _doubled(param):
    """SimulatedHuman.__init__ with kappa or epsilon doubled: the human breaks its stated parameter."""
    original = simulated.SimulatedHuman.__init__

    def init(self, *args, **kwargs):
        kwargs[param] = min(1.0, 2 * kwargs.get(param, 0.0))
        original(self, *args, **kwargs)

    return init


@pytest.mark.parametrize("task", MINIGRID)
@pytest.mark.parametrize("param, value", [("kappa", 0.2), ("epsilon", 0.15)])
def test_mutation_a_human_missing_or_erring_twice_as_often_is_violated(monkeypatch, task, param, value):
    """The random novice violates on most steps; the human is patched to miss (or err) at 2x its
    parameter, and the check, told the stated parameter, must say violated and name it."""
    human = {"epsilon": 0.05, "kappa": 0.05, "delay": 0, param: value}
    assert tight(log_of(task, human, seed=7), 0.99, human["epsilon"], human["kappa"]).verdict != VIOLATED
    monkeypatch.setattr(simulated.SimulatedHuman, "__init__", _doubled(param))
    rep = tight(log_of(task, human, seed=7), 0.99, human["epsilon"], human["kappa"])
    assert rep.verdict == VIOLATED, (rep.tight.margin, rep.effective)
    assert {"kappa": "kappa", "epsilon": "epsilon"}[param] in rep.tight.extra["attributed_to"]


def test_keyboard_profile_on_highway_is_an_epsilon_violation_at_epsilon_0():
    """The profile's quantised, rate-limited action is labelled by the oracle: eps_eff > 0 = eps.

    On highway-easy, whose steering range is highway-env's +-pi/4: there the keyboard's 0.25 steering
    quanta (11 deg) exceed the oracle's steering tolerance. On highway (+-0.15 rad) a quantum is
    2.1 deg, inside its 2.9 deg tolerance, and the same check there comes out inconclusive."""
    human = {"epsilon": 0.0, "kappa": 0.0, "delay": 0, "profile": "keyboard"}
    rep = tight(log_of("highway-easy", human, seed=0, steps=1500), 0.99, 0.0, 0.0, profile="keyboard")
    assert rep.effective["epsilon_eff"].value > 0
    assert rep.verdict == VIOLATED
    assert rep.tight.extra["attributed_to"] == "epsilon"
    assert rep.tight.extra["likely_cause"] == "device profile keyboard"


def _run_dir(path, df, human):
    """A run directory of a rollout log: config.toml with the human's [human] table, steps.csv."""
    import tomli_w

    path.mkdir()
    config = {"task": "rollout", "algo": "pvp", "steps": len(df), "seed": 0, "learner": {"gamma": 0.99},
              "human": {"kind": "simulated", **human}}
    (path / "config.toml").write_text(tomli_w.dumps(config))
    df.to_csv(path / "steps.csv", index=False)
    return path


def test_a_fatiguing_human_is_violated_under_its_start_kappa_and_the_report_says_why(tmp_path):
    """kappa rises from 0.05 to 0.6 over the run: the i.i.d. assumption fails, and the verdict can say no."""
    human = {"epsilon": 0.0, "kappa": 0.05, "kappa_end": 0.6}
    run = _run_dir(tmp_path / "run", log_of("minigrid-tworoom", human, seed=3), human)
    limit = make_task("minigrid-tworoom").max_episode_steps
    rep = check(run, confidence=CONFIDENCE, n_resamples=RESAMPLES, horizon=limit)
    assert rep.kappa == 0.05 and rep.verdict == VIOLATED
    assert "kappa" in rep.tight.extra["attributed_to"]
    assert any(n.startswith("fatigue (kappa -> 0.6)") for n in rep.notes)
    # the same human without fatigue holds its kappa
    steady = {"epsilon": 0.0, "kappa": 0.05}
    steady = _run_dir(tmp_path / "steady", log_of("minigrid-tworoom", steady, seed=3), steady)
    assert check(steady, confidence=CONFIDENCE, n_resamples=RESAMPLES, horizon=limit).verdict != VIOLATED


def test_a_noisy_humans_epsilon_is_measured_not_read_from_its_config(tmp_path):
    """Gaussian noise makes the human's own actions violate: with its configured epsilon (0) the check is
    violated on epsilon; by default it tests the measured epsilon_hat, which is what its actions do."""
    human = {"epsilon": 0.0, "kappa": 0.0, "action_noise": "gaussian", "action_sigma": 0.4}
    log = log_of("highway", human, novice="biased", seed=1)
    run = _run_dir(tmp_path / "run", log, human)
    nominal = check(run, epsilon=0.0, confidence=CONFIDENCE, n_resamples=RESAMPLES, horizon=log.attrs["horizon"])
    assert nominal.verdict == VIOLATED and nominal.tight.extra["attributed_to"] == "epsilon"
    rep = check(run, confidence=CONFIDENCE, n_resamples=RESAMPLES, horizon=log.attrs["horizon"])
    assert rep.epsilon == pytest.approx(rep.discounted.epsilon_hat.value) and rep.epsilon > 0
    assert rep.verdict != VIOLATED and any("epsilon is the measured epsilon_hat" in n for n in rep.notes)
