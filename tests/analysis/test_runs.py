"""analysis/runs.py: a run directory loads, and bad input gives a clear error naming what is missing or wrong
(the step log's own checks are tests/analysis/test_steps.py)."""

from __future__ import annotations

import numpy as np
import pytest

from analysis.bound import check
from analysis.runs import load_run, validate_steps
from tests.analysis.analysis_logs import eval_frame, merged_config, write_run


def test_load_run_reads_everything(tmp_path, steps):
    d = write_run(tmp_path / "r", steps, eval_df=eval_frame([200, 100], [0.5, 0.2]),
                  summary={"total_steps": len(steps)})
    run = load_run(d)
    assert len(run.steps) == len(steps) and run.summary == {"total_steps": len(steps)}
    assert list(run.eval["step"]) == [100, 200]  # sorted by step
    assert run.config["human"]["kind"] == "simulated" and run.gamma == 0.99
    assert run.name == "r"


def test_optional_files_may_be_missing(tmp_path, steps):
    run = load_run(write_run(tmp_path / "r", steps))
    assert run.eval is None and run.summary is None


def test_missing_directory(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        load_run(tmp_path / "nope")
    with pytest.raises(FileNotFoundError, match="does not exist"):
        check(tmp_path / "nope")


def test_missing_step_log(tmp_path):
    d = write_run(tmp_path / "r", None)
    with pytest.raises(FileNotFoundError, match=r"steps\.csv"):
        load_run(d)
    with pytest.raises(FileNotFoundError, match=r"steps\.csv"):
        check(d)


def test_missing_config(tmp_path, steps):
    d = write_run(tmp_path / "r", steps)
    (d / "config.toml").unlink()
    with pytest.raises(FileNotFoundError, match=r"config\.toml"):
        load_run(d)


@pytest.mark.parametrize(
    "column", ["intervene", "violation_human", "violation_behavior", "t", "episode", "cost"]
)
def test_missing_column_in_run(tmp_path, steps, column):
    d = write_run(tmp_path / "r", steps.drop(columns=[column]))
    with pytest.raises(ValueError, match=rf"missing column\(s\) {column}"):
        load_run(d)


@pytest.mark.parametrize("column", ["intervene", "violation_novice", "violation_behavior", "t"])
def test_missing_column_in_dataframe(steps, column):
    with pytest.raises(ValueError, match=column):
        check(steps.drop(columns=[column]), gamma=0.9)


def test_a_hand_made_frame_needs_only_the_bound_columns(steps):
    cols = ["episode", "t", "intervene", "violation_novice", "violation_human", "violation_behavior"]
    minimal = steps[cols]
    rep = check(minimal, gamma=0.9)
    assert rep.n_episodes == 5 and not rep.dropped_incomplete_episode


@pytest.mark.parametrize("gamma", [0.0, 1.0, -0.1, 1.5, float("nan"), "x"])
def test_gamma_outside_open_unit_interval(steps, gamma):
    with pytest.raises(ValueError, match="gamma"):
        check(steps, gamma=gamma)


def test_gamma_is_required_for_a_dataframe(steps):
    with pytest.raises(ValueError, match="gamma is required"):
        check(steps)


def test_bad_gamma_in_config(tmp_path, steps):
    d = write_run(tmp_path / "r", steps, config=merged_config(learner={"gamma": 1.0}))
    with pytest.raises(ValueError, match=r"learner\.gamma"):
        load_run(d)
    with pytest.raises(ValueError, match="gamma"):
        check(write_run(tmp_path / "ok", steps), gamma=1.0)


@pytest.mark.parametrize(
    ("key", "value"), [("epsilon", 1.5), ("kappa", -0.1), ("delay", -1), ("kind", "wheel")]
)
def test_bad_human_parameter_in_config(tmp_path, steps, key, value):
    d = write_run(tmp_path / "r", steps, config=merged_config(human={key: value}))
    with pytest.raises(ValueError, match=rf"human\.{key}"):
        load_run(d)


@pytest.mark.parametrize(("name", "value"), [("epsilon", 1.2), ("kappa", -0.5)])
def test_bad_parameter_argument(steps, name, value):
    with pytest.raises(ValueError, match=name):
        check(steps, gamma=0.9, **{name: value})


def test_bad_confidence(steps):
    with pytest.raises(ValueError, match="confidence"):
        check(steps, gamma=0.9, confidence=1.0)


def test_rows_are_sorted_by_step(steps):
    shuffled = steps.sample(frac=1.0, random_state=0)
    a = check(steps, gamma=0.9, epsilon=0.1, kappa=0.2).to_dict()
    b = check(shuffled, gamma=0.9, epsilon=0.1, kappa=0.2).to_dict()
    assert a == b


def test_empty_log(tmp_path, steps):
    with pytest.raises(ValueError, match="empty"):
        validate_steps(steps.iloc[:0])
    d = write_run(tmp_path / "r", steps)
    (d / "steps.csv").write_text("")
    with pytest.raises(ValueError, match="empty"):
        load_run(d)


def test_not_a_run_or_frame():
    with pytest.raises(TypeError, match="run directory"):
        check(42, gamma=0.9)


# -- files that do not hold numbers, and what is verified -----------------------------------------------
def test_text_in_a_numeric_column_names_the_file_column_and_row(tmp_path, steps):
    bad = steps.astype({"step": object, "cost": object})
    bad.loc[7, "step"] = "abc"
    d = write_run(tmp_path / "r", bad)
    with pytest.raises(ValueError, match=r"steps.csv: column step, row 7: 'abc' is not a number"):
        load_run(d)
    bad = steps.astype({"cost": object})
    bad.loc[3, "cost"] = "abc"
    with pytest.raises(ValueError, match=r"steps.csv: column cost, row 3: 'abc' is not a number"):
        load_run(write_run(tmp_path / "c", bad))


def test_a_nan_cost_is_an_error_not_dropped_from_the_sums(tmp_path, steps):
    bad = steps.copy()
    bad.loc[4, "cost"] = np.nan
    with pytest.raises(ValueError, match=r"column cost holds nan at row 4 \(1 row\(s\) in all\)"):
        load_run(write_run(tmp_path / "r", bad))
    with pytest.raises(ValueError, match=r"column cost holds nan"):
        validate_steps(bad)


def test_text_in_eval_csv_names_the_file_column_and_row(tmp_path, steps):
    ev = eval_frame([100, 200], [0.5, 0.2]).astype({"success_rate": object})
    ev.loc[1, "success_rate"] = "abc"
    with pytest.raises(ValueError, match=r"eval.csv: column success_rate, row 1: 'abc' is not a number"):
        load_run(write_run(tmp_path / "r", steps, eval_df=ev))


def test_a_hand_made_run_loads_but_is_said_to_be_unverified(tmp_path, steps):
    run = load_run(write_run(tmp_path / "r", steps))
    assert run.verified_by == "" and len(run.warnings) == 1 and "cannot be verified" in run.warnings[0]
