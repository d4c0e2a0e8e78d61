"""The imperfect-human study's runs grouped into human settings from their configs (issue #31)."""

import dataclasses

import pytest

from human_models.params import HumanParams
from paper_figures.human_settings import (
    NO_HUMAN,
    PERFECT,
    cpu_hours,
    finished_runs,
    human_setting,
    read_runs,
    run_dirs,
    setting_order,
    study_design,
)


@pytest.mark.parametrize(("human", "name"), [
    ({}, "perfect"),
    ({"epsilon": 0.3}, "ε 0.3"),
    ({"kappa": 0.5}, "κ 0.5"),
    ({"delay": 3}, "delay 3"),
    ({"action_noise": "gaussian", "action_sigma": 0.3}, "σ 0.3"),
    ({"kappa": 0.3, "lapse_length": 20.0}, "lapses L 20 at κ 0.3"),
    ({"profile": "keyboard"}, "keyboard"),
    ({"no_brake": True}, "no brake"),
    ({"kappa_end": 0.5}, "fatigue κ 0→0.5"),
    ({"kappa": 0.1, "kappa_end": 0.5, "delay_end": 2}, "fatigue κ 0.1→0.5, delay 0→2"),
    ({"delay": 3, "epsilon": 0.3}, "ε 0.3, delay 3"),
    ({"release_after": 5}, "release after 5"),
    ({"takeover_rule": "density", "action_sigma": 0.2}, "density rule σ 0.2"),
    ({"kind": "keyboard", "epsilon": 0.3}, "person (keyboard)"),
])
def test_a_setting_names_in_words_the_fields_that_differ_from_the_perfect_human(human, name):
    assert human_setting(human).name == name


def test_a_full_table_of_defaults_is_the_perfect_human_and_a_missing_field_takes_its_default():
    table = {k: v for k, v in dataclasses.asdict(HumanParams()).items() if v is not None}  # as TOML writes it
    assert human_setting({**table, "kind": "simulated"}).name == PERFECT
    assert human_setting({"epsilon": 0.0, "kappa": 0.5}).name == "κ 0.5"  # a config from before lapses existed


def test_an_algorithm_without_a_human_is_no_human_whatever_its_table_says(tmp_path, study_run):
    assert human_setting({"epsilon": 0.3}, uses_human=False).name == NO_HUMAN
    study_run(tmp_path / "a", algo="dqn", human={"epsilon": 0.3})
    runs, _ = read_runs(run_dirs(tmp_path))
    assert runs.human.tolist() == [NO_HUMAN] and runs.human_data.isna().all()


def test_settings_are_ordered_perfect_first_then_by_field_and_value(tmp_path, study_run):
    for i, human in enumerate([{"delay": 3}, {"epsilon": 0.3}, {}, {"kappa": 0.5}, {"epsilon": 0.1}]):
        study_run(tmp_path / f"r{i}", seed=i, human=human)
    runs, _ = read_runs(run_dirs(tmp_path))
    assert setting_order(runs) == ["perfect", "ε 0.1", "ε 0.3", "κ 0.5", "delay 3"]


def test_method_task_seed_and_human_come_from_the_config_never_from_the_directory_name(tmp_path, study_run):
    study_run(tmp_path / "wave" / "runs" / "iwr-highway-kappa0.9-s7", algo="pvp", seed=2, human={"epsilon": 0.3},
              success=0.8, final=0.7, rate=0.25)
    runs, notes = read_runs(run_dirs(tmp_path))
    row = runs.iloc[0]
    assert (row.algo, row.task, row.steps, row.seed, row.human) == ("pvp", "minigrid-fourroom", 2000, 2, "ε 0.3")
    assert (row.success, row.final, row.human_data) == (0.8, 0.7, 0.25) and notes == []


def test_unfinished_and_repeated_runs_are_left_out_and_said(tmp_path, study_run):
    study_run(tmp_path / "a", digest="same")
    study_run(tmp_path / "b", digest="same", seed=1)  # another copy of run a (the same sealed summary)
    study_run(tmp_path / "c", seed=2, total=1000)
    runs, notes = read_runs(run_dirs(tmp_path))
    assert runs.dir.tolist() == [str(tmp_path / "a")]
    assert any("unfinished (1000 of 2000 steps)" in n for n in notes)
    assert any("the same run as" in n and str(tmp_path / "b") in n for n in notes)


def test_finished_runs_leave_out_the_unreadable_the_unfinished_and_repeats_each_with_a_note(tmp_path, study_run):
    """The one reader of both studies' run directories (read_runs here, metadrive_runs.read_study)."""
    import json

    study_run(tmp_path / "a", digest="same")
    study_run(tmp_path / "b", digest="same")
    study_run(tmp_path / "c", total=10)
    (study_run(tmp_path / "d") / "summary.json").write_text("{")
    stopped = study_run(tmp_path / "e")
    (stopped / "summary.json").write_text(json.dumps({"total_steps": 2000, "stopped_by": "SIGTERM", "sha256": "e"}))
    dirs = run_dirs(tmp_path)
    notes: list[str] = []
    kept = [(d.name, cfg["steps"], s["total_steps"], parsed) for d, cfg, s, parsed in
            finished_runs(dirs, notes, name=lambda d: d.name, parse=lambda cfg: cfg["algo"])]
    assert kept == [("a", 2000, 2000, "pvp"), ("e", 2000, 2000, "pvp")]
    assert [n.split(" (")[0] for n in notes] == ["b: left out, the same run as a", "c: left out, unfinished",
                                                "d: left out, unreadable"]
    notes = []
    assert [d.name for d, *_ in finished_runs(dirs, notes, stopped=True)] == ["a"]
    assert notes[-1] == f"{tmp_path / 'e'}: left out, unfinished (2000 of 2000 steps, stopped by SIGTERM)"
    notes = []
    assert list(finished_runs([tmp_path / "a"], notes, parse=lambda cfg: int("x"))) == []  # a parse that fails
    assert notes == [f"{tmp_path / 'a'}: left out, unreadable (invalid literal for int() with base 10: 'x')"]


def test_a_co_trained_groups_wall_time_counts_once_in_the_cpu_hours(tmp_path, study_run):
    spec = {"base": {"task": "minigrid-fourroom", "steps": 2000}, "axes": {"algo": ["pvp", "bc"], "seed": [0, 1]},
            "batch": 2}
    design, notes = study_design([spec])
    assert notes == [] and sorted(zip(design.algo, design.group, strict=True)) == [("bc", 1), ("bc", 1),
                                                                                    ("pvp", 2), ("pvp", 2)]
    for algo, seed in (("pvp", 0), ("pvp", 1), ("bc", 0)):
        study_run(tmp_path / f"{algo}{seed}", algo=algo, seed=seed, wall=3600.0)
    study_run(tmp_path / "outside", algo="iwr", wall=3600.0)  # not in the design: trained alone
    runs, _ = read_runs(run_dirs(tmp_path))
    hours = dict(zip(runs.algo + runs.seed.astype(str), cpu_hours(runs, design), strict=True))
    assert hours == {"pvp0": 0.5, "pvp1": 0.5, "bc0": 1.0, "iwr0": 1.0}


def test_a_runs_measured_cpu_time_over_its_group_size_is_its_cpu_hours_where_summary_json_has_it(tmp_path, study_run):
    design, _ = study_design([{"base": {"task": "minigrid-fourroom", "steps": 2000}, "axes": {"seed": [0, 1]},
                               "batch": 2}])
    study_run(tmp_path / "a", seed=0, wall=7200.0, timing={"cpu_time": 1800.0, "group_size": 2})  # paused half
    study_run(tmp_path / "b", seed=1, wall=7200.0)  # older: no cpu_time, the wall over the design's group
    runs, _ = read_runs(run_dirs(tmp_path))
    assert dict(zip(runs.seed, cpu_hours(runs, design), strict=True)) == {0: 0.25, 1: 1.0}


def test_a_spec_that_cannot_be_expanded_is_a_note_not_an_error():
    design, notes = study_design([{"base": {"task": "minigrid-fourroom"}, "axes": {"human.kappa": [2.0]}}])
    assert design.empty and len(notes) == 1 and "not expanded" in notes[0] and "kappa" in notes[0]
