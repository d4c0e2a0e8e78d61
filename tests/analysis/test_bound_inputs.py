"""analysis.bound_inputs: what a bound check reads (the source, the human's parameters), the notes on a human
outside the theorem's assumptions, and where the horizon comes from."""

from __future__ import annotations

import numpy as np
import pytest

from analysis import bound
from analysis.bound_inputs import FROM_LOG, NO_RECORD, RECORDED, imperfection_notes, read_source, resolve_horizon
from tests.analysis.analysis_logs import frame_from_arrays, merged_config, simulate_human, write_run


def _lengths(df):
    return df.groupby("episode", sort=False).size().to_numpy()


def test_the_horizon_is_the_given_one_else_the_recorded_one_else_the_logs_time_limit_else_none():
    df = simulate_human(n_episodes=6, horizon=12, p_violate=0.3, seed=1)  # every episode truncated at 12
    lengths = _lengths(df)
    assert resolve_horizon(df, lengths, 30, recorded=20) == (30, "given")
    assert resolve_horizon(df, lengths, None, recorded=20) == (20, RECORDED)
    assert resolve_horizon(df, lengths, None) == (12, FROM_LOG)
    assert resolve_horizon(df, lengths, None, run=True) == (12, FROM_LOG + NO_RECORD)
    ended = df.assign(truncated=0, terminated=df["truncated"])  # no episode reached a time limit
    horizon, source = resolve_horizon(ended, lengths, None)
    assert horizon is None and source.startswith("none known") and not source.endswith(NO_RECORD)


def test_a_truncation_shorter_than_the_longest_episode_is_no_time_limit():
    z = np.zeros(30)
    df = frame_from_arrays([6, 12, 12], z, z, z).assign(terminated=0, truncated=0)
    df.loc[5, "truncated"] = 1  # the 6-step episode truncated, beside episodes of 12 that ended otherwise
    assert resolve_horizon(df, _lengths(df), None)[0] is None
    df.loc[17, "truncated"] = 1  # a 12-step one truncated too: the time limit is 12
    assert resolve_horizon(df, _lengths(df), None) == (12, FROM_LOG)


@pytest.mark.parametrize(("given", "recorded", "match"), [
    (0, None, "positive integer.*got 0$"),
    (True, None, "positive integer.*got True$"),
    (None, 2.5, r"got 2.5 \(the run's time limit"),
    (5, None, "horizon 5 is shorter than an episode of the log \\(12 steps\\)$"),
    (None, 5, r"horizon 5 is shorter .*\(the run's time limit"),
])
def test_a_bad_horizon_is_refused_naming_it_and_where_it_came_from(given, recorded, match):
    df = simulate_human(n_episodes=3, horizon=12, p_violate=0.3, seed=1)
    with pytest.raises(ValueError, match=match):
        resolve_horizon(df, _lengths(df), given, recorded=recorded)


def test_a_dataframe_source_needs_gamma_and_a_run_directory_gives_its_configured_human(tmp_path):
    df = simulate_human(n_episodes=3, horizon=8, p_violate=0.3, seed=1)
    with pytest.raises(ValueError, match="gamma is required"):
        read_source(df, None, None, None, [])
    assert read_source(df, 0.9, 0.1, None, [])[1:5] == ("<DataFrame>", 0.9, 0.1, None)
    with pytest.raises(TypeError, match="got int"):
        read_source(3, 0.9, None, None, [])
    cfg = merged_config(human={"kind": "simulated", "epsilon": 0.2, "kappa": 0.05, "delay": 2}, learner={"gamma": 0.95})
    run = write_run(tmp_path / "run", df, config=cfg, summary={"total_steps": len(df), "max_episode_steps": 8})
    steps, name, gamma, epsilon, kappa, delay, profile, info = read_source(run, None, None, 0.5, [])
    assert (name, gamma, epsilon, kappa, delay, profile) == (str(run), 0.95, 0.2, 0.5, 2, None)  # kappa passed wins
    assert len(steps) == len(df) and info["max_episode_steps"] == 8 and info["human_delay"] == 2


def test_a_persons_run_has_no_parameters_unless_passed_and_says_so(tmp_path):
    df = simulate_human(n_episodes=3, horizon=8, p_violate=0.3, seed=1)
    cfg = merged_config(human={"kind": "keyboard", "epsilon": 0.2, "kappa": 0.05})
    notes: list[str] = []
    out = read_source(write_run(tmp_path / "run", df, config=cfg), None, None, None, notes)
    assert out[3:5] == (None, None) and any("'keyboard'" in n for n in notes)


def test_each_imperfection_outside_the_iid_assumptions_gets_a_note():
    assert imperfection_notes({"human_lapse_length": 1, "human_takeover_rule": "oracle"}) == []
    notes = imperfection_notes({"human_kappa_end": 0.3, "human_delay_end": 2, "human_lapse_length": 4,
                                "human_no_brake": True, "human_takeover_rule": "density"})
    assert [n.split(" ")[0] for n in notes] == ["fatigue", "lapse_length", "no_brake:", "takeover_rule"]
    assert "kappa -> 0.3, delay -> 2" in notes[0]


def test_the_bound_module_still_exports_the_horizon_names():
    """Moved here from analysis.bound (issue 32); code importing them from there keeps working."""
    assert (bound.resolve_horizon, bound.RECORDED, bound.NO_RECORD) == (resolve_horizon, RECORDED, NO_RECORD)
    assert np.isin(["resolve_horizon", "RECORDED", "NO_RECORD"], bound.__all__).all()
