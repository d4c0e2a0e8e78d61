"""pvp_hitl.config_tables: TOML tables into checked dataclasses (on a small config of its own), and dotted keys."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import pytest

from pvp_hitl import config
from pvp_hitl.config import RunConfig
from pvp_hitl.config_tables import build, check_types, drop_none, set_key, unknown_keys


@dataclass
class Inner:
    rate: float = 0.5
    name: str | None = None


@dataclass
class Outer:
    count: int = 1
    sizes: list[int] = field(default_factory=lambda: [2])
    inner: Inner = field(default_factory=Inner)


TABLES = {"inner": Inner}


def test_build_reads_a_table_into_its_class_and_checks_every_value():
    obj = build(Outer, {"count": 3, "inner": {"rate": 1, "name": "x"}}, tables=TABLES)
    assert obj == Outer(count=3, inner=Inner(rate=1, name="x"))
    with pytest.raises(ValueError, match=r"config key inner\.rate must be float, got 'fast' \(str\)"):
        build(Outer, {"inner": {"rate": "fast"}}, tables=TABLES)
    with pytest.raises(ValueError, match=r"config key sizes must be list\[int\], got \[2\.5\]"):
        build(Outer, {"sizes": [2.5]}, tables=TABLES)
    with pytest.raises(ValueError, match=r"config key inner must be a table of Inner keys, got 3"):
        build(Outer, {"inner": 3}, tables=TABLES)


def test_every_unknown_key_of_every_table_is_listed_once_with_its_table_and_closest_key():
    data = {"cuont": 1, "inner": {"rat": 0.1, "zzz": 2}}
    assert unknown_keys(Outer, data, "", TABLES) == [("", Outer, "cuont", "count"), ("inner", Inner, "inner.rat",
                                                                                      "inner.rate"),
                                                     ("inner", Inner, "inner.zzz", None)]
    with pytest.raises(ValueError) as err:
        build(Outer, data, tables=TABLES)
    assert str(err.value) == ("unknown config key(s): cuont (did you mean count?), inner.rat (did you mean "
                              "inner.rate?), inner.zzz; known at the top: count, sizes, inner; "
                              "known in [inner]: rate, name")


@pytest.mark.parametrize("value", [float("nan"), float("inf"), True])
def test_check_types_refuses_non_finite_floats_and_bools_for_numbers(value):
    with pytest.raises(ValueError, match="config key pre.rate must be"):
        check_types(Inner(rate=value), "pre.")


def test_drop_none_drops_none_at_every_level_and_keeps_falsy_values():
    assert drop_none({"a": None, "b": 0, "c": {"d": None, "e": ""}, "f": []}) == {"b": 0, "c": {"e": ""}, "f": []}
    assert "name" not in drop_none(dataclasses.asdict(Outer()))["inner"]


def test_the_config_module_still_exports_set_key_and_check_types():
    """Moved here from pvp_hitl.config (issue 32); code importing them from there keeps working."""
    assert (config.set_key, config.check_types) == (set_key, check_types)


def test_set_key_sets_nested_keys_and_keeps_the_siblings():
    data = {"steps": 5, "learner": {"gamma": 0.9}}
    set_key(data, "learner.tau", 0.01)
    set_key(data, "learner.gamma", 0.95)
    set_key(data, "human.epsilon", 0.2)
    set_key(data, "seed", 3)
    set_key(data, "a.b.c", 1)
    assert data == {"steps": 5, "seed": 3, "learner": {"gamma": 0.95, "tau": 0.01}, "human": {"epsilon": 0.2},
                    "a": {"b": {"c": 1}}}
    del data["a"]
    cfg = RunConfig.from_dict(data)
    assert (cfg.learner.gamma, cfg.learner.tau, cfg.human.epsilon, cfg.seed, cfg.steps) == (0.95, 0.01, 0.2, 3, 5)


@pytest.mark.parametrize("data, dotted, message", [
    ({"human": {"epsilon": 0.0}}, "human.epsilon.x", "config key human.epsilon.x: human.epsilon is a value (0.0)"),
    ({"steps": 5}, "steps.x", "config key steps.x: steps is a value (5), not a table"),
    ({"human": {"epsilon": 0.0}}, "human", "config key human is a table (human.epsilon), not a value"),
    ({}, "learner..lr", "config key 'learner..lr' has an empty part"),
])
def test_a_dotted_key_below_a_value_is_refused_naming_it(data, dotted, message):
    with pytest.raises(ValueError) as err:  # used to raise TypeError: 'float' object does not support item assignment
        set_key(data, dotted, 1)
    assert message in str(err.value)
