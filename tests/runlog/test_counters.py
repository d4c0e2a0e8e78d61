"""A run's counters (runlog/counters.py): one crash-onset rule, counted step by step by the run and over a whole
step log by analysis, with the same result."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from runlog.counters import StepCounter, crash_onset, crash_onsets, new_counters


def _episodes(draw_steps):
    """(cost, episode end) per step -> the step log's cost and episode columns, and the counter's result."""
    counter = StepCounter(new_counters())
    costs, episodes = [], []
    for cost, end in draw_steps:
        costs.append(cost)
        episodes.append(counter.counters["episode"])
        counter.step({"intervene": 0, "cost": cost}, episode_end=end)
        if end:
            counter.end_episode(0)
    return np.array(costs, dtype=float), np.array(episodes), counter.counters


def test_a_crash_event_is_an_onset_of_cost_within_an_episode():
    assert crash_onset(1.0, in_cost=False) and not crash_onset(1.0, in_cost=True) and not crash_onset(0.0, False)
    # cost at steps 1, 2 (one event), 4, then a new episode starting with cost (a new event though step 5 had cost)
    costs, episodes, c = _episodes([(0, False), (1, False), (1, False), (0, False), (1, False), (1, True), (1, False)])
    assert c["crash_events"] == 3 and c["cost"] == 5 and c["episodes_done"] == 1
    assert crash_onsets(costs, episodes).tolist() == [False, True, False, False, True, False, True]


@given(st.lists(st.tuples(st.sampled_from([0.0, 0.5, 1.0]), st.booleans()), max_size=60))
def test_the_run_and_analysis_count_the_same_crash_events(steps):
    costs, episodes, c = _episodes(steps)
    assert int(crash_onsets(costs, episodes).sum()) == c["crash_events"]
    assert c["step"] == len(steps) and c["episodes_done"] == sum(end for _, end in steps)


def test_a_reopened_run_starts_its_episode_fresh():
    counter = StepCounter(new_counters())
    counter.step({"intervene": 1, "cost": 1.0}, episode_end=False)
    counter.new_episode()  # a resume abandons the episode a stop cut: the next step is a new one's first
    counter.step({"intervene": 0, "cost": 1.0}, episode_end=False)
    assert counter.counters["crash_events"] == 2 and counter.counters["human_steps"] == 1
