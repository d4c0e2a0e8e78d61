"""pvp_hitl/commands/human_flags.py: one flag per HumanParams field, generated; only the flags given are read."""

import argparse

from human_models.params import PARAMS
from pvp_hitl.commands.human_flags import HUMAN_FLAGS, add_human_flags, human_from_flags


def _parser():
    p = argparse.ArgumentParser()
    add_human_flags(p)
    return p


def test_there_is_one_flag_per_human_parameter_naming_its_config_key():
    assert [name for name, _ in HUMAN_FLAGS] == [spec.name for spec in PARAMS]
    assert all(key == f"human.{name}" for name, key in HUMAN_FLAGS)
    assert {a.option_strings[0] for a in _parser()._actions[1:]} == {spec.flag for spec in PARAMS}


def test_only_the_flags_given_become_human_parameters():
    assert human_from_flags(_parser().parse_args([])) == {}
    args = _parser().parse_args(["--kappa", "0.2", "--delay", "3"])
    assert human_from_flags(args) == {"kappa": 0.2, "delay": 3}
