"""HumanParams: each field declared whole (flags, sweep abbreviation, rule), the new fields' checks, the
combinations that cannot be, and what a task's action space refuses."""

import pytest

from human_models import HumanParams, make_simulated_human
from human_models.param_spec import Choice, Count, Flag, Probability, Real
from human_models.params import NUMERIC_PARAM_NAMES, PARAMS
from pvp_hitl import make_task
from pvp_hitl.commands import rollout as rollout_cmd
from pvp_hitl.commands import train as train_cmd
from pvp_hitl.commands.human_flags import human_from_flags
from pvp_hitl.sweeps import spec as sweep


def _flag_value(param):
    """A command line setting ``param`` to a valid non-default value, and the value."""
    rule = param.rule
    if isinstance(rule, Count):
        return [param.flag, str(rule.minimum + 2)], rule.minimum + 2
    if isinstance(rule, Probability):
        return [param.flag, "0.25"], 0.25
    if isinstance(rule, Real):
        return [param.flag, str(rule.minimum + 0.5)], rule.minimum + 0.5
    if isinstance(rule, Choice):
        return [param.flag, rule.choices[-1]], rule.choices[-1]
    assert isinstance(rule, Flag)
    return [param.flag], True


@pytest.mark.parametrize("param", PARAMS, ids=[p.name for p in PARAMS])
def test_every_field_has_a_train_and_a_rollout_flag_a_sweep_abbreviation_and_a_rule(param, monkeypatch):
    """A field added to HumanParams cannot be half-declared: its flags, id prefix and check all follow."""
    monkeypatch.setenv("COLUMNS", "400")  # argparse wraps no help line
    argv, value = _flag_value(param)
    train, rollout = train_cmd.parser(), rollout_cmd.parser()
    assert getattr(train_cmd.config_from_args(train.parse_args(argv)).human, param.name) == value
    assert human_from_flags(rollout.parse_args(argv)) == {param.name: value}
    assert human_from_flags(train.parse_args([])) == human_from_flags(rollout.parse_args([])) == {}
    for parser in (train, rollout):
        text = " ".join(parser.format_help().split())
        assert param.flag in text and " ".join(param.help_text.split()) in text
    assert sweep._ABBREV[f"human.{param.name}"] == param.abbrev
    with pytest.raises(ValueError, match=rf"^config key human\.{param.name}\b"):
        HumanParams(**{param.name: "not-a-value"}).check("config key human.")
    HumanParams(**{param.name: value}).check()


def test_the_numeric_fields_are_those_with_a_numeric_rule():
    assert NUMERIC_PARAM_NAMES == ("delay", "epsilon", "kappa", "release_after", "action_sigma", "lapse_length",
                                   "kappa_end", "epsilon_end", "delay_end", "density_threshold")


@pytest.mark.parametrize(
    "params, match",
    [({"action_noise": "uniform"}, "action_noise must be one of 'none', 'gaussian', 'teacher'"),
     ({"action_sigma": -0.1}, "action_sigma must be a finite number >= 0.0"),
     ({"lapse_length": 0.5}, "lapse_length must be a finite number >= 1.0"),
     ({"kappa_end": 1.5}, "kappa_end must be a probability"),
     ({"epsilon_end": "0.1"}, "epsilon_end must be a probability"),
     ({"delay_end": -1}, "delay_end must be an integer >= 0"),
     ({"no_brake": 1}, "no_brake must be true or false"),
     ({"takeover_rule": "always"}, "takeover_rule must be one of 'oracle', 'density'"),
     ({"takeover_rule": "density", "density_threshold": 0}, "density_threshold must be a finite number > 0.0"),
     ({"kappa": 0.5, "lapse_length": 1.5}, r"lapse_length 1.5 is shorter than 1/\(1 - kappa\) = 2 at kappa 0.5"),
     ({"kappa": 0.1, "kappa_end": 0.8, "lapse_length": 3}, "shorter than 1/.* = 5 at kappa 0.8"),
     ({"kappa": 0.2, "kappa_end": 1.0, "lapse_length": 3}, "with kappa moving to 1"),
     ({"takeover_rule": "density", "delay": 2}, "delay 2: takeover_rule 'density' decides afresh every step"),
     ({"takeover_rule": "density", "release_after": 3}, "release_after 3: takeover_rule 'density'"),
     ({"density_threshold": 0.1}, "density_threshold 0.1 applies to takeover_rule 'density' only"),
     ({"action_sigma": 0.1}, "action_sigma 0.1 applies to action_noise 'gaussian' or 'teacher'")],
)
def test_bad_values_and_impossible_combinations_are_refused_naming_the_field(params, match):
    with pytest.raises(ValueError, match=match):
        HumanParams(**params).check("config key human.").check_combinations("config key human.")


@pytest.mark.parametrize("params", [{"kappa": 1.0, "lapse_length": 4}, {"kappa": 0.5, "lapse_length": 2},
                                    {"kappa": 0.0, "kappa_end": 0.5, "lapse_length": 2},
                                    {"kappa": 0.9, "lapse_length": 1}])
def test_lapses_accept_kappa_0_or_1_throughout_and_lengths_from_the_iid_run_length(params):
    assert HumanParams(**params).check().check_combinations() is not None


@pytest.mark.parametrize("params", [{"action_noise": "gaussian", "action_sigma": 0.1}, {"no_brake": True},
                                    {"takeover_rule": "density", "action_sigma": 0.1}, {"profile": "keyboard"}])
def test_discrete_tasks_refuse_the_continuous_imperfections(params):
    name = next(iter(params))
    message = f"{name}: .* applies to continuous actions; task 'minigrid-empty' is discrete"
    with pytest.raises(ValueError, match=message):
        make_simulated_human(make_task("minigrid-empty"), **params)


def test_a_deterministic_expert_needs_a_declared_std_for_teacher_noise_and_the_density_rule():
    task = make_task("highway")
    for params in ({"action_noise": "teacher"}, {"takeover_rule": "density"}):
        with pytest.raises(ValueError, match="action_sigma must be > 0 for .* the expert is deterministic"):
            make_simulated_human(task, **params)
    with pytest.raises(ValueError, match="needs the run's step budget"):
        make_simulated_human(task, kappa_end=0.5)  # fatigue without a horizon
    task.close()


def test_no_brake_needs_a_task_that_declares_its_throttle_axis():
    from pvp_hitl.tasks.highway import Highway

    class NoThrottle(Highway):
        throttle_axis = None

    with pytest.raises(ValueError, match="no_brake: task 'highway' declares no throttle axis"):
        make_simulated_human(NoThrottle(), no_brake=True)
