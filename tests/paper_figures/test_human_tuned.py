"""Hyper-parameters chosen per human on validation (paper_figures/human_tuned.py): the value with the best mean
validation success over the study's seeds is chosen and scored on test, a tie keeps the study's value, a value
without a run at every seed is not eligible, and a verdict can change with the choice."""

from pathlib import Path

import pandas as pd
import pytest

from paper_figures.human_settings import read_runs, run_dirs
from paper_figures.human_tuned import annotate, choose, report, tuned_verdicts

ORDER = {"perfect": (), "ε 0.3": (("epsilon", 0.3, "ε 0.3"),)}
RESULTS = Path(__file__).resolve().parents[2] / "paper_figures" / "results"


def _runs(cells: dict[tuple[str, str, float, bool], dict[int, tuple[float, float]]]) -> pd.DataFrame:
    """cells: (algo, human, value, in the study) -> {seed: (validation success, test success)}."""
    rows = [{"task": "minigrid-fourroom", "steps": 2000, "algo": algo, "human": human, "order": ORDER[human],
             "seed": seed, "uses_human": True, "value": value, "in_study": study, "val": val, "success": test}
            for (algo, human, value, study), seeds in cells.items() for seed, (val, test) in seeds.items()]
    return pd.DataFrame(rows)


def test_the_value_with_the_best_mean_validation_success_is_chosen_and_scored_on_test():
    runs = _runs({("iwr", "ε 0.3", 500, True): {0: (0.8, 0.7), 1: (0.8, 0.8)},
                  ("iwr", "ε 0.3", 100, False): {0: (0.9, 0.95), 1: (1.0, 0.9)},
                  ("iwr", "ε 0.3", 50, False): {0: (1.0, 0.1), 1: (1.0, 0.1), 2: (1.0, 0.1)}})
    row = choose(runs).iloc[0]
    assert row.chosen == 50 and row.study_value == 500  # 50's mean validation 1.0 beats 100's 0.95
    assert row.chosen_scores == [0.1, 0.1] and row.study_scores == [0.7, 0.8]  # the study's seeds only (not 2)
    assert row["values"] == "50: 1.00, 100: 0.95, 500: 0.80" and bool(row.tuned)


def test_a_tie_keeps_the_studys_value_and_a_value_short_of_a_seed_is_not_eligible():
    runs = _runs({("pvp", "perfect", 32, True): {0: (0.9, 0.9), 1: (0.9, 0.8)},
                  ("pvp", "perfect", 8, False): {0: (0.9, 0.5), 1: (0.9, 0.5)},
                  ("pvp", "perfect", 4, False): {0: (1.0, 1.0)}})  # better, but without seed 1
    row = choose(runs).iloc[0]
    assert row.chosen == 32 and row["values"] == "8: 0.90, 32: 0.90"
    alone = choose(_runs({("pvp", "perfect", 32, True): {0: (0.9, 0.9), 1: (0.9, 0.8)}})).iloc[0]
    assert not alone.tuned and alone.chosen == 32
    assert choose(_runs({("pvp", "perfect", 8, False): {0: (1.0, 1.0)}})).empty  # no study cell: nothing chosen


def test_a_verdict_at_the_studys_values_can_turn_around_at_the_chosen_ones():
    seeds = range(4)
    runs = _runs({("pvp", "ε 0.3", 32, True): {s: (0.5, 0.80 + 0.01 * s) for s in seeds},
                  ("pvp", "ε 0.3", 8, False): {s: (0.4, 0.10) for s in seeds},
                  ("iwr", "ε 0.3", 500, True): {s: (0.3, 0.40 + 0.01 * s) for s in seeds},
                  ("iwr", "ε 0.3", 100, False): {s: (0.9, 0.95 + 0.01 * s) for s in seeds}})
    judged = tuned_verdicts(choose(runs)).iloc[0]
    assert judged["PVP vs best (study's values)"] == "better"  # 0.8 against IWR's 0.4 at 500 passes
    assert judged["PVP vs best (chosen on validation)"] == "worse"  # against IWR's 0.95 at 100
    assert judged["chosen"] == "PVP gradient_steps 32, IWR round_epochs 100"
    assert judged["best interactive baseline (chosen on validation)"] == "IWR"  # no BC here: the same baseline
    assert judged["PVP vs best interactive (chosen on validation)"] == "worse"
    untuned = _runs({("pvp", "ε 0.3", 32, True): {s: (0.5, 0.8) for s in seeds},
                     ("iwr", "ε 0.3", 500, True): {s: (0.3, 0.4) for s in seeds}})
    assert tuned_verdicts(choose(untuned)).empty  # nobody tuned: the study's own verdict stands, none here


def test_a_choice_carried_by_one_seed_is_not_credited_with_that_seeds_score():
    # one lucky seed (3) makes 8 gradient steps look best on validation. Left out in turn, seeds 0-2 each still see
    # seed 3 and choose 8; seed 3 left out, seeds 0-2 choose the study's 32, so seed 3 is scored at 32, not at 8
    seeds = range(4)
    runs = _runs({("pvp", "ε 0.3", 32, True): {s: (0.5, 0.6) for s in seeds},
                  ("pvp", "ε 0.3", 8, False): {**{s: (0.4, 0.2) for s in range(3)}, 3: (1.0, 0.9)},
                  ("iwr", "ε 0.3", 500, True): {s: (0.5, 0.55 + 0.01 * s) for s in seeds},
                  ("iwr", "ε 0.3", 100, False): {s: (0.4, 0.1) for s in seeds}})
    rows = choose(runs).set_index("algo")
    assert rows.loc["pvp", "chosen"] == 8  # mean validation 0.55 against 0.50, carried by seed 3
    assert rows.loc["pvp", "chosen_scores"] == [0.2, 0.2, 0.2, 0.9]
    assert rows.loc["pvp", "held-out choices"] == "8, 8, 8, 32"
    assert rows.loc["pvp", "held_out_scores"] == [0.2, 0.2, 0.2, 0.6]
    judged = tuned_verdicts(choose(runs)).iloc[0]
    assert judged["PVP vs best (chosen on validation)"] == "tied"  # seed 3's 0.9 widens PVP's interval to IWR's
    assert judged["PVP vs best (chosen on the other seeds)"] == "worse"

def test_annotate_reads_the_tuned_key_and_the_validation_score_from_a_committed_run():
    check = RESULTS / "checks" / "minigrid-imitation-passes-noise"
    runs, _ = read_runs(run_dirs(check))
    rows = annotate(runs, in_study=False)
    iwr = rows[(rows.algo == "iwr") & (rows.human == "ε 0.5")]
    assert set(iwr.value) == {100} and len(iwr) == 5 and not iwr.in_study.any()
    assert iwr.val.between(0, 1).all()
    pvp = rows[rows.algo == "pvp"]
    assert set(pvp.value) == {8}


@pytest.mark.parametrize("extra", [False, True], ids=["study-only", "with-a-tuning-dir"])
def test_the_report_writes_its_two_files_and_says_when_nothing_was_tuned(tmp_path, extra):
    study, _ = read_runs(run_dirs(RESULTS / "human_sweep" / "s12-minigrid"))
    dirs = [RESULTS / "checks" / "minigrid-imitation-passes-noise"] if extra else []
    files, text = report(study, dirs, tmp_path)
    assert sorted(f.name for f in files) == ["human_sweep_tuned.csv", "human_sweep_tuned_verdicts.csv"]
    tuned = pd.read_csv(tmp_path / "human_sweep_tuned.csv")
    if extra:
        iwr = tuned[(tuned.algo == "iwr") & (tuned.human == "ε 0.5")].iloc[0]
        assert iwr.study_value == 500 and iwr.chosen == 100  # 100 passes: 0.97 on validation, against 0.57
    else:
        assert tuned.empty and text.startswith("No method has runs at more than one value")


def test_no_runs_of_a_tuned_method_give_an_empty_table_not_an_error(tmp_path):
    empty = pd.DataFrame(columns=["task", "steps", "algo", "human", "order", "seed", "uses_human", "success", "dir"])
    files, text = report(empty, [], tmp_path)
    assert pd.read_csv(tmp_path / "human_sweep_tuned.csv").empty and text.startswith("No method has runs")
