"""The proxy-value figure's statistics (paper_figures/proxy_values.py): per evaluation a mean and band over seeds,
at the last one the gap Q(s, a_h) - Q(s, a_n) against the largest magnitude, and the verdict on CQL's larger values."""

import pandas as pd
import pytest

from paper_figures import proxy_values as pv


def curves(scale: dict[str, float], task: str = "highway") -> pd.DataFrame:
    """Two evaluations x two seeds per algo; the human's action valued above the novice's."""
    return pd.DataFrame([{"task": task, "algo": algo, "step": step, "seed": seed,
                          "q_behavior": k * (step / 100 + seed), "q_novice": k * (step / 100 + seed) - k / 2}
                         for algo, k in scale.items() for step in (100, 200) for seed in (0, 1)])


def test_stats_are_one_row_per_evaluation_with_a_mean_and_band_over_seeds():
    stats = pv._stats(curves({"pvp": 1.0}))
    assert list(stats.step) == [100, 200] and list(stats.n_seeds) == [2, 2]
    assert stats.q_behavior_mean.tolist() == pytest.approx([1.5, 2.5])
    assert (stats.q_novice_low <= stats.q_novice_mean).all() and (stats.q_novice_mean <= stats.q_novice_high).all()


def test_the_summary_reads_the_last_evaluation_and_the_largest_magnitude():
    table, verdicts = pv.summarise(pv._stats(curves({"pvp": 1.0, "pvp-cql": 10.0})))
    pvp = table.set_index("algo").loc["pvp"]
    assert (pvp["step"], pvp["Q(s, a_h)"], pvp["Q(s, a_n)"], pvp["gap"]) == (200, 2.5, 2.0, 0.5)
    assert (pvp["max |Q| over training"], pvp["gap / max |Q|"]) == (2.5, 0.2)
    assert verdicts == ["highway: max |Q| PVP 2.5 vs CQL 25.0, relative gap PVP 0.2 vs CQL 0.2; PVP Q(s,a_h) > "
                        "Q(s,a_n): True; claim (CQL's values larger in magnitude) reproduces"]


def test_the_claim_does_not_reproduce_when_pvps_values_are_the_larger_and_needs_both_methods():
    _, verdicts = pv.summarise(pv._stats(curves({"pvp": 10.0, "pvp-cql": 1.0})))
    assert verdicts[0].endswith("does not reproduce")
    table, verdicts = pv.summarise(pv._stats(curves({"pvp": 1.0}, task="minigrid-fourroom")))
    assert len(table) == 1 and verdicts == []  # no CQL run: no verdict
