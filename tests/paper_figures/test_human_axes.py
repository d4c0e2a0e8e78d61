"""paper_figures/human_axes.py: the study's cells laid along each axis of the human model."""

import json

import pandas as pd
import pytest

from paper_figures.human_axes import axis_of, axis_points, report
from paper_figures.human_settings import human_setting, read_runs, run_dirs, study_design
from paper_figures.human_sweep import LABELS, cells


def _table(tmp_path, study_run, cases):
    for i, (human, algo, values) in enumerate(cases):
        for seed, v in enumerate(values):
            study_run(tmp_path / "runs" / f"{algo}-{i}-s{seed}", algo=algo, seed=seed, human=json.loads(human),
                      success=v, rate=0.1 + v / 10)
    runs, _ = read_runs(run_dirs(tmp_path / "runs"))
    runs["cpu_hours"] = 0.0
    return cells(runs, study_design([])[0])


def test_a_one_part_setting_is_on_its_axis_at_its_value_and_the_others_on_none():
    assert axis_of(human_setting({"epsilon": 0.3}).order) == ("epsilon", 0.3)
    assert axis_of(human_setting({"delay": 6}).order) == ("delay", 6.0)
    assert axis_of(human_setting({"action_noise": "gaussian", "action_sigma": 0.6}).order) == ("action_noise", 0.6)
    assert axis_of(human_setting({"kappa": 0.3, "lapse_length": 50}).order) == ("lapse_length", 50.0)
    assert axis_of(human_setting({"kappa_end": 0.8}).order) == ("fatigue", 0.8)  # κ from 0 to 0.8
    assert axis_of(human_setting({}).order) is None  # the perfect human: placed by axis_points
    assert axis_of(human_setting({"epsilon": 0.3, "kappa": 0.5}).order) is None  # two things at once
    assert axis_of(human_setting({"no_brake": True}).order) is None  # no value: not an axis


def test_the_perfect_human_is_the_zero_of_each_axis_the_task_has_but_the_lapses(tmp_path, study_run):
    table = _table(tmp_path, study_run, [
        ("{}", "pvp", [0.9, 0.8]), ('{"epsilon": 0.3}', "pvp", [0.5, 0.6]), ('{"epsilon": 0.5}', "pvp", [0.2, 0.3]),
        ('{"kappa": 0.3, "lapse_length": 20}', "pvp", [0.7, 0.7]), ('{"no_brake": true}', "pvp", [0.4, 0.4]),
        ("{}", "hg-dagger", [1.0, 1.0]), ('{"epsilon": 0.3}', "hg-dagger", [0.9, 0.95])])
    points = axis_points(table)
    eps = points[points.axis == "epsilon"].set_index(["algo", "value"])
    assert eps.loc[("pvp", 0.0), "human"] == "perfect" and eps.loc[("pvp", 0.0), "success_mean"] == pytest.approx(0.85)
    assert eps.loc[("pvp", 0.5), "success_mean"] == pytest.approx(0.25) and eps.loc[("hg-dagger", 0.3), "runs"] == 2
    assert sorted(points.axis.unique()) == ["epsilon", "lapse_length"]  # no κ axis, no "no brake" axis
    lapses = points[points.axis == "lapse_length"]
    assert list(lapses.value) == [20.0] and "perfect" not in set(lapses.human)
    assert eps.loc[("pvp", 0.3), "human_data_mean"] == pytest.approx(0.155)


def test_report_writes_the_figure_and_the_points(tmp_path, study_run):
    table = _table(tmp_path, study_run, [("{}", "pvp", [0.9, 0.8]), ('{"delay": 3}', "pvp", [0.5, 0.6])])
    files = report(table, tmp_path / "out", "test", LABELS)
    assert sorted(p.name for p in files) == ["human_sweep_axes.csv", "human_sweep_axes.pdf", "human_sweep_axes.png"]
    points = pd.read_csv(tmp_path / "out" / "human_sweep_axes.csv")
    assert list(zip(points.axis, points.value, strict=True)) == [("delay", 0.0), ("delay", 3.0)]
    empty = report(table.iloc[:0], tmp_path / "empty", "test", LABELS)  # no cells: a figure that says so
    assert all(p.stat().st_size > 0 for p in empty)
