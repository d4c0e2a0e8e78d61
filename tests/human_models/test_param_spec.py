"""The declaration of one human parameter (human_models/param_spec.py): a field's metadata, its rule,
the help it generates, and the refusal of a field declared by halves."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from human_models.param_spec import Choice, Count, Flag, Probability, Real, param, param_specs


@dataclass
class Declared:
    count: int = param(2, help="a count", abbrev="n", rule=Count(1), in_old_ids=True)
    rate: float = param(0.05, help="a rate", abbrev="r", rule=Probability())
    end: float | None = param(None, help="an end (default: the rate)", abbrev="e", rule=Real(0.0))
    device: str = param("", help="a device", abbrev="d", rule=Choice(("pad", "wheel"), empty=True))
    on: bool = param(False, help="a switch", abbrev="o", rule=Flag())


def test_a_field_declared_without_param_is_refused_naming_it():
    @dataclass
    class Half:
        fine: int = param(0, help="h", abbrev="f", rule=Count(0))
        bare: float = 0.0

    with pytest.raises(TypeError, match=r"Half\.bare is not declared with .*param\(\)"):
        param_specs(Half)


def test_the_specs_carry_each_fields_name_default_abbreviation_and_flag_in_order():
    specs = param_specs(Declared)
    assert [(s.name, s.default, s.abbrev, s.flag) for s in specs] == [
        ("count", 2, "n", "--count"), ("rate", 0.05, "r", "--rate"), ("end", None, "e", "--end"),
        ("device", "", "d", "--device"), ("on", False, "o", "--on")]
    assert [s.in_old_ids for s in specs] == [True, False, False, False, False]


def test_the_help_says_the_default_unless_it_is_none_empty_or_false():
    assert [s.help_text for s in param_specs(Declared)] == [
        "a count (default 2)", "a rate (default 0.05)", "an end (default: the rate)", "a device", "a switch"]


def test_each_rule_gives_the_flags_parsing():
    kwargs = {s.name: s.flag_kwargs() for s in param_specs(Declared)}
    assert kwargs["count"]["type"] is int and kwargs["rate"]["type"] is float and kwargs["end"]["type"] is float
    assert kwargs["device"]["choices"] == ["pad", "wheel"]
    assert (kwargs["on"]["action"], kwargs["on"]["default"]) == ("store_true", None)  # absent: the config's value


@pytest.mark.parametrize("name, value, message", [
    ("count", 0, "x.count must be an integer >= 1, got 0"), ("count", True, "x.count must be an integer"),
    ("rate", 1.5, r"x.rate must be a probability in \[0, 1\], got 1.5"), ("rate", None, "x.rate must be a prob"),
    ("end", -1.0, "x.end must be a finite number >= 0.0, got -1.0"), ("device", "keys", "x.device must be one of "
                                                                       "pad, wheel or empty, got 'keys'"),
    ("on", 1, "x.on must be true or false, got 1")])
def test_a_bad_value_is_refused_naming_the_prefixed_field_and_the_value(name, value, message):
    spec = next(s for s in param_specs(Declared) if s.name == name)
    with pytest.raises(ValueError, match=message):
        spec.check(value, "x.")


def test_none_passes_where_it_is_the_default_and_nothing_chosen_passes_an_empty_choice():
    specs = {s.name: s for s in param_specs(Declared)}
    specs["end"].check(None)
    for value in ("", None, "pad"):
        specs["device"].check(value)
