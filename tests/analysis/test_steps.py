"""analysis/steps.py: a step log's checks (the invariant, 0/1 indicators, episodes counted from 0 and contiguous,
done flags only at an episode's end) and the episodes a stop left incomplete or cut."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from analysis.runs import validate_steps
from analysis.steps import drop_cut_episodes, drop_incomplete_last, last_episode_complete
from tests.analysis.analysis_logs import frame_from_arrays


def test_invariant_is_checked(steps):
    bad = steps.copy()
    row = int(np.flatnonzero(bad["intervene"].to_numpy() == 0)[0])
    bad.loc[row, "violation_behavior"] = 1 - bad.loc[row, "violation_novice"]
    with pytest.raises(ValueError, match="violation_behavior"):
        validate_steps(bad)


def test_non_binary_indicator(steps):
    bad = steps.copy()
    bad.loc[0, "violation_novice"] = 2
    with pytest.raises(ValueError, match="violation_novice must hold only 0/1"):
        validate_steps(bad)


def test_missing_values(steps):
    bad = steps.astype({"intervene": float}).copy()
    bad.loc[3, "intervene"] = np.nan
    with pytest.raises(ValueError, match="intervene has missing values"):
        validate_steps(bad)


def test_in_episode_index_must_count_from_zero(steps):
    bad = steps.copy()
    bad.loc[bad["episode"] == 1, "t"] += 1
    with pytest.raises(ValueError, match="column t"):
        validate_steps(bad)


def test_episodes_must_be_contiguous():
    df = frame_from_arrays([3, 3, 3], np.zeros(9), np.zeros(9), np.zeros(9))
    df["episode"] = [0, 0, 0, 1, 1, 1, 0, 0, 0]
    with pytest.raises(ValueError, match="contiguous"):
        validate_steps(df)


def test_done_flag_inside_an_episode(steps):
    bad = steps.copy()
    bad.loc[0, "terminated"] = 1
    with pytest.raises(ValueError, match="terminated is set at row 0"):
        validate_steps(bad)


def _episodes(ends):
    """One row per (episode, t); ``ends[e]`` the done flag of episode e's last row (the others 0)."""
    rows = [(e, t, int(t == 2 and done)) for e, done in enumerate(ends) for t in range(3)]
    return pd.DataFrame(rows, columns=["episode", "t", "terminated"]).assign(truncated=0)


def test_the_last_episode_is_complete_when_its_last_row_is_done_or_the_log_has_no_done_columns():
    assert last_episode_complete(_episodes([1, 1]))
    assert not last_episode_complete(_episodes([1, 0]))
    assert last_episode_complete(pd.DataFrame({"episode": [0, 0]}))


def test_an_incomplete_last_episode_is_dropped_unless_it_is_the_only_one():
    kept, dropped = drop_incomplete_last(_episodes([1, 1, 0]))
    assert dropped and kept.episode.unique().tolist() == [0, 1] and kept.index.tolist() == list(range(6))
    whole, dropped = drop_incomplete_last(_episodes([0]))
    assert not dropped and len(whole) == 3


def test_episodes_a_stop_cut_before_the_last_are_dropped_and_named():
    kept, cut = drop_cut_episodes(_episodes([1, 0, 1, 0]))
    assert cut == [1] and kept.episode.unique().tolist() == [0, 2, 3]  # the last one is drop_incomplete_last's
    assert drop_cut_episodes(_episodes([1, 1]))[1] == []
    assert drop_cut_episodes(pd.DataFrame({"episode": [0, 1]}))[1] == []
