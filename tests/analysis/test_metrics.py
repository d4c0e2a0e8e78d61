"""Table-1 metrics from a run directory."""

from __future__ import annotations

import math
import subprocess
import sys

import pytest

from analysis.metrics import TABLE_COLUMNS, metrics_table, training_metrics
from tests.analysis.analysis_logs import eval_frame, merged_config, simulate_human, write_run


def test_training_metrics(tmp_path):
    df = simulate_human(n_episodes=12, horizon=15, p_violate=0.4, kappa=0.3, epsilon=0.2, seed=4)
    df["cost"] = df["violation_behavior"] * 0.5
    ev = eval_frame([300, 100, 200], [0.9, 0.1, 0.5])  # unsorted on purpose
    d = write_run(tmp_path / "r", df, eval_df=ev, summary={"total_steps": len(df), "human_steps": 0})
    m = training_metrics(d)
    assert m["human_data_usage"] == int(df["intervene"].sum()) > 0
    assert m["total_data_usage"] == len(df)
    assert m["intervention_rate"] == pytest.approx(df["intervene"].mean())
    assert m["total_safety_cost"] == pytest.approx(0.5 * df["violation_behavior"].sum())
    assert m["eval_step"] == 300 and m["test_success_rate"] == 0.9
    assert m["test_episodic_return"] == ev.loc[0, "episodic_return"]
    assert m["test_route_completion"] == ev.loc[0, "route_completion"]
    assert m["test_episodic_cost"] == ev.loc[0, "episodic_cost"]
    assert len(m["mismatches"]) == 1 and "human_steps" in m["mismatches"][0]


def test_training_metrics_without_eval(tmp_path):
    df = simulate_human(n_episodes=3, horizon=5, p_violate=0.4, seed=1)
    m = training_metrics(write_run(tmp_path / "r", df))
    assert math.isnan(m["test_success_rate"]) and m["eval_step"] is None and m["mismatches"] == []


def test_metrics_table_mean_and_std_over_seeds(tmp_path):
    dirs = []
    for seed, algo in [(0, "pvp"), (1, "pvp"), (0, "dqn")]:
        df = simulate_human(n_episodes=5, horizon=10, p_violate=0.5, seed=seed)
        dirs.append(write_run(tmp_path / f"{algo}{seed}", df, config=merged_config(algo=algo, seed=seed),
                              eval_df=eval_frame([10], [0.2 + 0.4 * seed])))
    t = metrics_table(dirs)
    assert list(t["algo"]) == ["dqn", "pvp"] and list(t["n_runs"]) == [1, 2]
    pvp = t[t["algo"] == "pvp"].iloc[0]
    assert pvp["test_success_rate_mean"] == pytest.approx(0.4)
    assert pvp["test_success_rate_std"] == pytest.approx(0.4 / math.sqrt(2))
    assert all(f"{c}_mean" in t.columns for c in TABLE_COLUMNS)
    with pytest.raises(ValueError, match="group_by"):
        metrics_table(dirs, group_by=("nope",))


def test_analysis_never_imports_torch_or_pvp_hitl():
    code = (
        "import sys, analysis, analysis.bound, analysis.cli, analysis.estimators, analysis.metrics, "
        "analysis.plots, analysis.runs\n"
        "bad = [m for m in sys.modules if m.split('.')[0] in ('torch', 'pvp_hitl', 'human_models')]\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_human_share_cuts_the_log_into_windows_whose_shares_average_to_the_total():
    import numpy as np

    from analysis.metrics import human_share

    df = simulate_human(n_episodes=20, horizon=15, p_violate=0.4, kappa=0.2, epsilon=0.3, seed=2)
    share = human_share(df, windows=7)
    sizes = [len(p) for p in np.array_split(np.arange(len(df)), 7)]
    assert list(share.step_end) == list(np.cumsum(sizes))  # steps 0..n-1: each window's last step + 1
    assert np.average(share.human_share, weights=sizes) == pytest.approx(df["intervene"].mean())
    assert share.takeovers.sum() == df["takeover_start"].sum()
    in_control = df[df.intervene == 1]
    weights = [((df.intervene == 1) & df.index.isin(p)).sum() for p in np.array_split(np.arange(len(df)), 7)]
    assert np.nansum(share.human_violation * np.array(weights)) == pytest.approx(in_control.violation_human.sum())


def test_human_share_gives_nan_violation_in_a_window_the_human_never_controlled_and_names_bad_windows():
    from analysis.metrics import human_share

    df = simulate_human(n_episodes=4, horizon=10, p_violate=0.4, kappa=0.0, epsilon=0.0, seed=3)
    df.loc[:19, "intervene"] = 0
    share = human_share(df, windows=2)
    assert share.human_share[0] == 0 and math.isnan(share.human_violation[0])
    for bad in (0, len(df) + 1, 2.5, True):
        with pytest.raises(ValueError, match=f"got {bad!r}"):
            human_share(df, windows=bad)
    with pytest.raises(ValueError, match="'takeover_start'"):
        human_share(df.drop(columns=["takeover_start"]), windows=2)
