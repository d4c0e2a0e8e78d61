"""runlog/checks.py: each check returns the value in its canonical type or names the key and the value."""

import math

import pytest

from runlog.checks import check_choice, check_count, check_probability, check_real


@pytest.mark.parametrize("value", [0, 1, 0.25, 0.5])
def test_a_probability_in_the_closed_unit_interval_comes_back_as_a_float(value):
    out = check_probability("human.kappa", value)
    assert out == float(value) and type(out) is float


@pytest.mark.parametrize("value", [-0.01, 1.01, math.nan, True, "0.5", None])
def test_anything_else_is_not_a_probability_and_the_error_names_the_key_and_value(value):
    with pytest.raises(ValueError, match=rf"human\.kappa must be a probability in \[0, 1\], got {value!r}"):
        check_probability("human.kappa", value)


def test_a_count_is_an_integer_at_least_the_minimum():
    assert check_count("steps", 3, 1) == 3 and type(check_count("steps", 3, 1)) is int
    assert check_count("delay", 0, 0) == 0
    for bad in (0, 2.0, True, "3"):
        with pytest.raises(ValueError, match=f"steps must be an integer >= 1, got {bad!r}"):
            check_count("steps", bad, 1)


def test_a_real_is_finite_and_at_least_or_strictly_above_the_minimum():
    assert check_real("lr", 1, 0.0) == 1.0 and type(check_real("lr", 1, 0.0)) is float
    assert check_real("lr", 0.0, 0.0) == 0.0
    with pytest.raises(ValueError, match="lr must be a finite number > 0.0, got 0.0"):
        check_real("lr", 0.0, 0.0, strict=True)
    for bad in (math.inf, math.nan, -1.0, False):
        with pytest.raises(ValueError, match="lr must be a finite number >= 0.0"):
            check_real("lr", bad, 0.0)


def test_a_choice_is_one_of_the_choices_and_the_error_lists_them():
    assert check_choice("side", "above", ("above", "below")) == "above"
    with pytest.raises(ValueError, match="side must be one of 'above', 'below', got 'left'"):
        check_choice("side", "left", ("above", "below"))
