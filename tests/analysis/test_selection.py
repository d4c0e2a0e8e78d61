"""analysis/selection.py: a hyper-parameter chosen on validation over common seeds, its test scores read back."""

import math

import pandas as pd
import pytest

from analysis.selection import choose_on_validation, held_out_scores, scores_at


def _runs(cells: dict[tuple[str, float], dict[int, float]]) -> pd.DataFrame:
    """(configuration, value) -> {seed: validation score}; test = 1 - validation, to tell them apart."""
    return pd.DataFrame([{"cfg": cfg, "lr": lr, "seed": s, "val": v, "test": 1 - v}
                         for (cfg, lr), seeds in cells.items() for s, v in seeds.items()])


def test_without_a_preference_the_values_are_compared_on_the_seeds_they_all_have():
    runs = _runs({("a", 1e-3): {0: 0.5, 1: 0.7, 2: 0.0}, ("a", 3e-4): {0: 0.8, 1: 0.8},
                  ("b", 1e-3): {0: 0.4, 1: 0.6}, ("b", 3e-4): {0: 0.6, 1: 0.4}})
    choice = choose_on_validation(runs, ["cfg"], "lr").set_index("cfg")
    assert choice.loc["a", "chosen"] == 3e-4 and choice.loc["a", "seeds"] == [0, 1]  # seed 2 only at 1e-3
    assert choice.loc["a", "validation"] == {3e-4: pytest.approx(0.8), 1e-3: pytest.approx(0.6)}
    assert choice.loc["b", "chosen"] == 3e-4  # a tie: the first in sorted order
    assert scores_at(runs, choice.reset_index().iloc[0], ["cfg"], "lr", 3e-4, "test") == pytest.approx([0.2, 0.2])


def test_a_preferred_value_sets_the_seeds_wins_a_tie_and_must_itself_be_eligible():
    runs = _runs({("a", 1.0): {0: 0.5, 1: 0.5}, ("a", 2.0): {0: 0.5, 1: 0.5}, ("a", 3.0): {0: 0.9},
                  ("b", 1.0): {0: math.nan, 1: 0.5}, ("b", 2.0): {0: 0.9, 1: 0.9}})
    choice = choose_on_validation(runs, ["cfg"], "lr", preferred=lambda g: 2.0 if g.cfg.iloc[0] == "a" else 1.0)
    assert list(choice.cfg) == ["a"]  # b's preferred value has a run without a validation score: left out
    row = choice.iloc[0]
    assert row.chosen == 2.0 and row.preferred == 2.0 and set(row.validation) == {1.0, 2.0}  # 3.0 lacks seed 1
    at_three = scores_at(runs, row, ["cfg"], "lr", 3.0, "test")  # over the compared seeds: NaN where none ran
    assert at_three[0] == pytest.approx(0.1) and math.isnan(at_three[1])


def test_a_missing_column_is_named():
    with pytest.raises(ValueError, match="no column 'val'"):
        choose_on_validation(pd.DataFrame({"lr": [1], "seed": [0]}), [], "lr")


def test_held_out_scores_score_each_seed_at_the_value_the_other_seeds_chose():
    # seed 2 alone prefers 2.0 (0.9 vs 0.1); seeds 0 and 1 prefer 1.0. Choosing on all seeds picks 1.0 (mean 0.63 vs
    # 0.57); leaving seed 0 out, seeds 1 and 2 tie at 0.5 and the preferred 2.0 wins the tie.
    runs = _runs({("a", 1.0): {0: 0.9, 1: 0.9, 2: 0.1}, ("a", 2.0): {0: 0.1, 1: 0.1, 2: 0.9}, ("a", 3.0): {0: 0.9}})
    choice = choose_on_validation(runs, ["cfg"], "lr", preferred=lambda g: 2.0).iloc[0]
    assert choice.chosen == 1.0 and choice.seeds == [0, 1, 2]
    got = held_out_scores(runs, choice, ["cfg"], "lr", "test", preferred=lambda g: 2.0)
    assert [v for v, _ in got] == [2.0, 2.0, 1.0]  # never 3.0: not eligible on the compared seeds
    assert [t for _, t in got] == pytest.approx([0.9, 0.9, 0.9])  # test = 1 - val: each seed at its held-out value
    assert scores_at(runs, choice, ["cfg"], "lr", 1.0, "test") == pytest.approx([0.1, 0.1, 0.9])  # the in-sample pick


def test_held_out_scores_of_a_single_seed_have_nothing_to_choose_on():
    runs = _runs({("a", 1.0): {0: 0.9}, ("a", 2.0): {0: 0.1}})
    choice = choose_on_validation(runs, ["cfg"], "lr").iloc[0]
    [(value, score)] = held_out_scores(runs, choice, ["cfg"], "lr", "test")
    assert value is None and math.isnan(score)
