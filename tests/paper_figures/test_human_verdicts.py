"""The rule of the study's verdicts (paper_figures/human_verdicts.py): disjoint intervals and two seeds a side, the
best baseline among those with two seeds, and who counts as a baseline."""

import numpy as np

from paper_figures.human_verdicts import DEMONSTRATIONS_ONLY, best_baseline, is_baseline, verdict


def test_the_verdict_needs_disjoint_intervals_and_two_seeds_a_side():
    assert verdict([0.9, 0.95, 1.0], [0.1, 0.2, 0.15]) == "better"
    assert verdict([0.1, 0.2, 0.15], [0.9, 0.95, 1.0]) == "worse"
    assert verdict([0.5, 0.9, 0.1], [0.4, 0.8, 0.2]) == "tied"
    assert verdict([0.9], [0.1, 0.2]) == "n/a"
    assert verdict([0.9, 0.8], [0.1, np.nan]) == "n/a"  # one finite seed on the baseline's side


def test_the_best_baseline_has_the_highest_mean_among_those_with_two_seeds():
    assert best_baseline({"iwr": [0.9, 0.8], "hg-dagger": [1.0], "haco": [0.5, 0.6]}) == "iwr"  # HG: one seed
    assert best_baseline({"hg-dagger": [1.0], "haco": [0.5]}) == "hg-dagger"  # none has two: any of them
    assert best_baseline({"iwr": [np.nan, 0.9], "haco": [0.5, 0.6]}) == "haco"  # a NaN seed does not count
    assert best_baseline({}) is None


def test_a_baseline_learns_from_the_human_and_is_not_pvp():
    assert is_baseline("hg-dagger", True) and is_baseline("bc", True)
    assert not is_baseline("pvp", True) and not is_baseline("pvp-released", True)
    assert not is_baseline("td3", False) and not is_baseline("expert", True)
    assert DEMONSTRATIONS_ONLY == ("bc",)
