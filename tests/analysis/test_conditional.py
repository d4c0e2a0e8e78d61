"""analysis/conditional.py: the human's own rates per step, P(I = 0 | C_n = 1) ≤ κ and P(C_h = 1 | I = 1) ≤ ε,
on hand-made step logs."""

import math

import numpy as np
import pandas as pd
import pytest

from analysis.conditional import clopper_pearson, conditional_verdicts, indicators, rate_test
from analysis.verdicts import HOLDS, INCONCLUSIVE, VIOLATED


def _steps(episode, intervene, v_novice, v_human):
    return pd.DataFrame({"episode": episode, "intervene": intervene, "violation_novice": v_novice,
                         "violation_human": v_human})


def test_the_indicators_are_the_misses_among_violating_proposals_and_the_errors_in_control():
    df = _steps([3, 3, 3, 7, 7], [0, 1, 1, 0, 1], [1, 1, 0, 1, 0], [0, 0, 1, 0, 0])
    ind = indicators(df)
    x, pos = ind["kappa_conditional"]
    assert x.tolist() == [1.0, 0.0, 1.0] and pos.tolist() == [0, 0, 1]  # episodes 3, 3, 7: positions 0, 0, 1
    x, pos = ind["epsilon_in_control"]
    assert x.tolist() == [0.0, 1.0, 0.0] and pos.tolist() == [0, 0, 1]


def test_a_human_who_misses_every_violation_is_violated_and_one_who_misses_none_holds():
    n = 400
    always = rate_test(np.ones(n), np.arange(n) // 10, theta=0.1, confidence=0.95, name="kappa_conditional")
    never = rate_test(np.zeros(n), np.arange(n) // 10, theta=0.1, confidence=0.95, name="kappa_conditional")
    assert always.verdict == VIOLATED and never.verdict == HOLDS
    assert always.margin.value == pytest.approx(0.1 - 1.0) and never.extra["rate"].value == 0.0
    at = always.extra["decided_at_step"]  # the first prefix of the log on which the test already says violated
    prefix = lambda k: rate_test(np.ones(k), np.arange(k) // 10, theta=0.1, confidence=0.95,  # noqa: E731
                                 name="kappa_conditional").verdict
    assert prefix(at) == VIOLATED and prefix(at - 1) != VIOLATED
    assert always.extra["decided_at"] == (at - 1) // 10 + 1  # the episode count when it was reached


def test_without_any_step_the_rate_is_undefined_and_the_verdict_inconclusive():
    v = rate_test(np.zeros(0), np.zeros(0, dtype=int), theta=0.2, confidence=0.9, name="epsilon_in_control")
    assert v.verdict == INCONCLUSIVE and v.extra["n_steps"] == 0 and math.isnan(v.extra["rate"].value)
    assert all(math.isnan(e) for e in clopper_pearson(0, 0, 0.9))


def test_conditional_verdicts_tests_each_rate_against_its_own_parameter():
    n = 300
    df = _steps(np.arange(n) // 30, np.arange(n) % 2, np.ones(n), np.zeros(n))  # every other violation missed
    v = conditional_verdicts(df, kappa=0.9, epsilon=0.05, confidence=0.95)
    assert v["kappa_conditional"].verdict == HOLDS and v["epsilon_in_control"].verdict == HOLDS
    v = conditional_verdicts(df, kappa=0.1, epsilon=0.05, confidence=0.95)
    assert v["kappa_conditional"].verdict == VIOLATED and v["epsilon_in_control"].verdict == HOLDS
