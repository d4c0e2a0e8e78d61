"""The bound on the study's PVP runs (paper_figures/human_bound.py): the verdict and the measured human come
from a run's steps.csv or its committed bound.json, never invented."""

import json
import math

import pandas as pd

from paper_figures.human_bound import bound_table, bound_verdict


def test_the_bound_comes_from_a_committed_bound_json_or_is_not_checked(tmp_path, study_run):
    d = study_run(tmp_path / "a")
    assert bound_verdict(d) == ("not checked", "only the committed small files (no steps.csv, no bound.json)", {})
    (d / "bound.json").write_text(json.dumps({"tight": {"verdict": "violated", "attributed_to": "kappa"}}))
    verdict, source, human = bound_verdict(d)
    assert (verdict, source) == ("violated (kappa)", "committed bound.json")
    assert math.isnan(human["kappa_hat"]) and math.isnan(human["epsilon_hat"])  # the file has no estimates


def test_the_measured_human_is_the_reports_effective_kappa_hat_and_epsilon_hat(tmp_path, study_run):
    d = study_run(tmp_path / "a")
    effective = {"kappa_hat": {"value": 0.0, "low": 0.0, "high": 0.0}, "kappa_eff": {"value": 0.1},
                 "epsilon_eff": {"value": 0.42, "low": 0.40, "high": 0.44}}
    (d / "bound.json").write_text(json.dumps({"tight": {"verdict": "inconclusive"}, "effective": effective}))
    assert bound_verdict(d) == ("inconclusive", "committed bound.json", {"kappa_hat": 0.0, "epsilon_hat": 0.42})
    (d / "bound.json").write_text(json.dumps({"tight": None, "effective": effective}))  # a person's run
    verdict, source, human = bound_verdict(d)
    assert verdict == "not checked" and "without a tight verdict" in source and human["epsilon_hat"] == 0.42


def test_the_table_counts_verdicts_and_averages_the_measured_human_over_pvps_runs():
    runs = pd.DataFrame({"task": "highway", "steps": 30000, "algo": ["pvp", "pvp", "hg-dagger"],
                         "human": "σ 0.3", "order": 1, "bound": ["inconclusive", "inconclusive", ""],
                         "bound_source": "committed bound.json", "kappa_hat": [0.0, 0.0, math.nan],
                         "epsilon_hat": [0.40, 0.44, math.nan]})
    table = bound_table(runs, "pvp")
    assert len(table) == 1 and table.loc[0, "PVP runs"] == 2 and table.loc[0, "bound verdicts"] == "inconclusive 2"
    assert table.loc[0, "ε̂ (measured)"].startswith("0.42 [0.40, 0.44]") and table.loc[0, "κ̂ (measured)"] == "0.00"
