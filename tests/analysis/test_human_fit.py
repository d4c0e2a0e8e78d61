"""The estimators of a simulated human's parameters (analysis/human_fit.py) on small hand-made step logs, where each
count and estimate can be worked out by hand (docs/design.md, "The human model")."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from analysis.human_fit import (
    braking,
    delays,
    density_threshold,
    lapse_length,
    miss_rate,
    noise_sigma,
    progress,
    ramp,
    ramp_change,
    transitions,
)


def _log(violation: list[int], intervene: list[int], step: list[int] | None = None) -> pd.DataFrame:
    step = list(range(len(violation))) if step is None else step
    return pd.DataFrame({"step": step, "violation_novice": violation, "intervene": intervene})


# violating steps 0 1 2 4 5; missed 0 1 4: pairs (0,1) miss->miss, (1,2) miss->noticed, (4,5) miss->noticed
LOG = _log([1, 1, 1, 0, 1, 1], [0, 0, 1, 0, 0, 1])


def test_transitions_count_consecutive_violating_pairs_by_whether_the_first_was_missed():
    assert transitions(LOG) == (1, 3, 0, 0)
    assert transitions(_log([1, 1, 1], [1, 0, 0])) == (1, 1, 1, 1)  # noticed -> missed -> missed
    assert transitions(_log([1, 1, 1], [0, 0, 0], step=[0, 1, 5])) == (1, 1, 0, 0)  # 1 -> 5 is no pair
    assert transitions(LOG.iloc[::-1]) == (1, 3, 0, 0)  # read in step order


def test_lapse_length_is_one_over_one_minus_the_stay_probability_and_nan_without_a_pair():
    est = lapse_length(LOG)
    assert est.value == pytest.approx(1.5) and est.low <= 1.5 <= est.high
    assert lapse_length(_log([1, 1], [0, 0])).high == math.inf  # 1 of 1 stayed
    assert math.isnan(lapse_length(_log([1, 0, 1], [0, 0, 1])).value)


def test_miss_rate_is_the_share_of_violating_steps_missed_with_its_interval():
    est = miss_rate(LOG)
    assert est.value == pytest.approx(3 / 5) and 0 <= est.low < 0.6 < est.high <= 1
    assert miss_rate(LOG, confidence=0.5).high < est.high  # a lower confidence, a narrower interval
    assert math.isnan(miss_rate(_log([0, 0], [0, 1])).value)


def test_ramp_recovers_a_line_through_start_and_end_and_its_change():
    rng = np.random.default_rng(0)
    x = np.linspace(0, 1, 400)
    y = 0.2 + 0.5 * x + rng.normal(0, 0.01, x.size)
    start, end = ramp(x, y)
    assert start.value == pytest.approx(0.2, abs=0.01) and end.value == pytest.approx(0.7, abs=0.01)
    assert start.low < 0.2 < start.high and end.low < 0.7 < end.high
    change = ramp_change(x, y)
    assert change.value == pytest.approx(0.5, abs=0.02) and change.low > 0
    assert math.isnan(ramp(np.zeros(5), np.ones(5))[0].value) and math.isnan(ramp_change(np.ones(5), x[:5]).value)


def test_progress_maps_the_steps_onto_0_to_1():
    steps = pd.DataFrame({"step": [0, 2, 4]})
    assert progress(steps).tolist() == [0.0, 1.0, 2.0]  # the log's 3 rows: horizon 3
    assert progress(steps, horizon=5).tolist() == [0.0, 0.5, 1.0]


def test_delays_measure_each_takeover_from_its_triggering_violation_within_an_episode():
    steps = pd.DataFrame({
        "episode": [0] * 6 + [1] + [2] * 2,
        "step": list(range(9)),
        "violation_novice": [0, 1, 1, 0, 1, 0, 1, 1, 0],
        "intervene": [0, 0, 1, 1, 1, 0, 1, 0, 0],
    })
    # episode 0: triggered at 1, taken over at 2 (delay 1), held to 4; episode 1: at once; episode 2: cut by its end
    assert delays(steps).to_dict("list") == {"step": [1, 6], "delay": [1, 0]}


def _actions(novice: np.ndarray, human: np.ndarray, intervene: np.ndarray | None = None) -> pd.DataFrame:
    cols = {f"action_novice_{k}": novice[:, k] for k in range(novice.shape[1])}
    cols |= {f"action_human_{k}": human[:, k] for k in range(human.shape[1])}
    if intervene is not None:
        cols["intervene"] = intervene
    return pd.DataFrame(cols)


def test_noise_sigma_recovers_a_clipped_gaussian_noise():
    rng = np.random.default_rng(1)
    mu = rng.uniform(-0.9, 0.9, (2000, 2))
    steps = _actions(mu, np.clip(mu + rng.normal(0, 0.3, mu.shape), -1, 1))
    est = noise_sigma(steps)
    assert est.low < 0.3 < est.high and est.value == pytest.approx(0.3, rel=0.05)
    with pytest.raises(ValueError, match="no action_human_k columns"):
        noise_sigma(steps.drop(columns=["action_human_0", "action_human_1"]))


def test_density_threshold_brackets_the_thresholds_that_reproduce_the_takeovers():
    novice = np.array([[0.0], [0.1], [2.0], [3.0]])
    steps = _actions(novice, np.zeros((4, 1)), np.array([0, 0, 1, 1]))  # takes over when the novice is far
    low, high = density_threshold(steps, sigma=1.0)
    density = np.exp(-0.5 * novice[:, 0] ** 2) / math.sqrt(2 * math.pi)
    assert (low, high) == pytest.approx((density[2], density[1])) and low < high
    low, high = density_threshold(steps.assign(intervene=[1, 0, 0, 1]), sigma=1.0)
    assert low >= high  # a takeover at the closest proposal: no threshold reproduces it


def test_braking_counts_the_humans_negative_throttles():
    human = np.array([[0.0, -0.5], [0.3, 0.2], [0.1, -0.1]])
    assert braking(_actions(human, human), axis=1) == (2, 3)
    assert braking(_actions(human, human), axis=0) == (0, 3)
