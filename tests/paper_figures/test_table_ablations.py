"""The ablation table's rows and verdicts (paper_figures/table_ablations.py): ours beside the paper's CARLA row, or
Table 1's where CARLA has none, and the verdict of each ablation's drop from PVP."""

import pandas as pd

from paper_figures import table_ablations as ta


def metrics(successes: dict[str, list[float]]) -> pd.DataFrame:
    return pd.DataFrame([{"algo": algo, "test_success_rate": s, "human_data_usage": 1000.0 * (k + 1),
                          "test_route_completion": s} for algo, ss in successes.items() for k, s in enumerate(ss)])


def test_rows_follow_the_ablation_order_and_skip_variants_without_runs():
    rows, _ = ta.rows_for(metrics({"pvp-reward": [0.9] * 3, "pvp": [0.9, 0.95, 1.0], "pvp-no-bb": [0.1, 0.2, 0.3]}),
                          "highway", "1000 steps x 3 seeds")
    assert [r["method"] for r in rows] == ["pvp", "pvp-no-bb", "pvp-reward"]
    pvp, no_bb, _ = rows
    assert (pvp["drop from PVP"], pvp["PVP vs it"], pvp["paper: drop from PVP"]) == ("–", "–", "–")
    assert (no_bb["seeds"], no_bb["drop from PVP"], no_bb["PVP vs it"]) == ("3", "+0.75", "better")
    assert (no_bb["paper: success"], no_bb["paper: drop from PVP"]) == ("0.33", "+0.40")  # CARLA: 0.73 - 0.33
    assert no_bb["paper: source"] == "tab:carla-exp-ablation (CARLA)" and no_bb["paper: human data"] == "2.8K"


def test_a_variant_missing_from_carla_is_set_beside_table_1s_row():
    rows, _ = ta.rows_for(metrics({"pvp": [0.9, 0.9], "pvp-no-td": [0.2, 0.3]}), "minigrid-fourroom", "b")
    no_td = rows[1]
    assert no_td["paper: source"] == "tab:comparing-hl-methods (MetaDrive)" and no_td["paper: route completion"] == "–"
    assert (no_td["paper: success"], no_td["paper: human data"], no_td["paper: drop from PVP"]) == ("0.22", "13.5K",
                                                                                                    "+0.64")


def test_an_ablation_reproduces_when_pvp_is_better_and_the_drop_has_the_papers_sign():
    _, verdicts = ta.rows_for(metrics({"pvp": [0.9, 0.95, 1.0], "pvp-no-bb": [0.1, 0.2, 0.3],
                                       "pvp-no-nb": [0.9, 0.95, 1.0], "pvp-cql": [0.95, 1.0, 1.0]}), "highway", "b")
    assert verdicts[0].startswith("highway: pvp-no-bb drop +0.75 (paper +0.40), PVP better: reproduces")
    assert verdicts[1].endswith("PVP tied: does not reproduce at this budget")
    assert "does not reproduce" in verdicts[2]


def test_the_reward_variant_reproduces_unless_pvp_is_worse():
    for reward, says in [([0.5, 0.55, 0.6], "reproduces"), ([0.9, 0.95, 1.0], "does not"),
                         ([0.1, 0.2, 0.3], "reproduces")]:  # tied, PVP worse, PVP better
        _, [verdict] = ta.rows_for(metrics({"pvp": [0.5, 0.55, 0.6], "pvp-reward": reward}), "highway", "b")
        assert "claim 'the reward brings no significant gain'" in verdict and verdict.endswith(says), reward
