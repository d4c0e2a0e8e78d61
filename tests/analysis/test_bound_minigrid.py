"""The bound on logs of the real simulated human (human_models.SimulatedHuman) in MiniGrid.

Uses ``pvp_hitl.envs.rollout.rollout_log``, which rolls out a fixed novice with the simulated human and
returns a steps.csv-shaped DataFrame. With delay 0 the human satisfies the paper's assumptions
(each violating proposal is missed with probability kappa, each action in control violates with
probability at most epsilon), so ``S <= (kappa + epsilon psi)/(1-gamma)`` must hold at the 99% level.
"""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from analysis.bound import check
from analysis.runs import STEP_COLUMNS, validate_steps
from pvp_hitl.envs.rollout import rollout_log

TASK = "minigrid-empty"
STEPS = 3000


@settings(max_examples=12, deadline=None, derandomize=True)
@given(
    epsilon=st.floats(0.0, 0.5),
    kappa=st.floats(0.0, 0.5),
    gamma=st.floats(0.8, 0.99),
    novice=st.sampled_from(["random", "biased"]),
    seed=st.integers(0, 2**16),
)
def test_params_bound_holds_for_the_simulated_human(epsilon, kappa, gamma, novice, seed):
    df = rollout_log(TASK, human={"epsilon": epsilon, "kappa": kappa, "delay": 0}, novice=novice,
                     steps=STEPS, seed=seed)
    validate_steps(df, required=STEP_COLUMNS, source="rollout_log")
    rep = check(df, gamma=gamma, epsilon=epsilon, kappa=kappa, confidence=0.99, n_resamples=1000)
    d = rep.discounted
    assert rep.n_episodes >= 10
    assert d.holds_measured is True
    assert d.holds_params is True, (d.lhs, d.bound_params)
    # with delay 0 a violating proposal goes through only when missed: P(I=0 | Cn=1) is kappa
    assert d.holds_eff is True


def test_delayed_simulated_human_breaks_the_nominal_bound():
    """A perfect but slow human (kappa = epsilon = 0, delay 2): the nominal bound is 0, S is not."""
    df = rollout_log(TASK, human={"epsilon": 0.0, "kappa": 0.0, "delay": 2}, novice="random",
                     steps=STEPS, seed=1)
    d = check(df, gamma=0.95, epsilon=0.0, kappa=0.0).discounted
    assert d.bound_params.value == 0.0 and d.S.value > 0
    assert d.holds_params is False
    assert d.kappa_eff.value > 0 and d.holds_eff is True
