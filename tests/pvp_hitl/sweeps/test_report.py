"""The sweep report (pvp_hitl/sweeps/report.py): aggregates over seeds with analysis.seeds' intervals, lists the runs
it skips, and refuses edited or unreadable results."""

from __future__ import annotations

import pandas as pd
import pytest

from pvp_hitl import cli
from pvp_hitl.sweeps import driver
from pvp_hitl.sweeps import report as report_mod
from pvp_hitl.sweeps import spec as sweep
from tests.pvp_hitl.sweeps.tiny import GRID, spec


def test_report_aggregates_over_seeds(grid):
    out, _ = grid
    table = report_mod.report(out, plot=True)
    assert len(table) == 4 and set(table["n_runs"]) == {2} and set(table["seeds"]) == {"0 1"}
    assert {"human.epsilon", "algo", "task"} <= set(table.columns) and "seed" not in table.columns
    for col in ("intervention_rate_mean", "intervention_rate_std", "test_success_rate_mean", "S_mean",
                "bound_params_mean", "tight_holds", "tight_violated"):
        assert col in table.columns
    pvp = table[(table["algo"] == "pvp") & (table["human.epsilon"] == 0.1)].iloc[0]
    from analysis.metrics import training_metrics

    rates = [training_metrics(out / "runs" / r.id)["intervention_rate"] for r in sweep.expand(spec(GRID))
             if r.config["algo"] == "pvp" and r.config["human"]["epsilon"] == 0.1]
    assert pvp["intervention_rate_mean"] == pytest.approx(sum(rates) / 2)
    from analysis.seeds import bootstrap_ci, fmt_ci

    _, low, high = bootstrap_ci(rates)  # the interval over seeds is analysis.seeds', as in paper_figures
    assert (pvp["intervention_rate_low"], pvp["intervention_rate_high"]) == pytest.approx((low, high))
    cell = fmt_ci(pvp["intervention_rate_mean"], low, high, spec=".3g")
    dqn = table[table["algo"] == "dqn"]  # no human: no bound columns (S would be the novice's violations)
    assert dqn["S_mean"].isna().all() and (dqn["tight_n"] == 0).all()
    assert pvp["tight_n"] == 2 and pvp["S_mean"] == pvp["S_mean"]
    per_run, _ = report_mod.run_rows(out)
    assert per_run[per_run["algo"] == "dqn"]["bound_error"].str.contains("no human").all()
    assert pd.read_csv(out / "report.csv").shape[0] == 4
    md = (out / "report.md").read_text()
    assert f"| {cell} " in md and "95 % percentile-bootstrap interval over seeds" in md
    assert "\n|:--" in md  # analysis.tables.markdown's table (tabulate), not a hand-written one
    assert {p.name for p in (out / "plots").glob("*.png")} >= {"bound_epsilon_pvp.png", "learning_curves.png"}


def test_report_skips_and_lists_a_done_run_whose_log_is_gone(tmp_path, capsys):
    out = tmp_path / "out"
    driver.run(spec({"seed": [0, 1]}, steps=150), out, workers=2, progress=False)
    broken = sorted((out / "runs").iterdir())[0]
    (broken / "steps.csv").unlink()
    table = report_mod.report(out)
    assert int(table["n_runs"].sum()) == 1 and int(table["n_failed"].sum()) == 1
    assert broken.name in capsys.readouterr().err
    assert f"- {broken.name}:" in (out / "report.md").read_text()


def test_a_corrupt_sweep_index_is_a_named_error(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "index.sqlite").write_bytes(b"this is not a database, only some bytes" * 100)
    with pytest.raises(ValueError, match="the sweep index .*index.sqlite is unreadable"):
        report_mod.report(out)
    with pytest.raises(ValueError, match="is unreadable"):
        driver.run(spec({"seed": [0]}, steps=50), out, workers=1, progress=False)


def test_report_refuses_a_run_whose_eval_csv_was_edited_unless_allowed(tmp_path, capsys):
    out = tmp_path / "out"
    driver.run(spec({"seed": [0, 1]}, steps=150), out, workers=1, progress=False)
    edited = sorted((out / "runs").iterdir())[0]
    rows = (edited / "eval.csv").read_text().splitlines()
    cells = rows[-1].split(",")
    cells[2] = "0.95"  # the last test row's success_rate
    (edited / "eval.csv").write_text("\n".join([*rows[:-1], ",".join(cells)]) + "\n")
    assert cli.main(["report", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{edited / 'eval.csv'} differs from what the run wrote" in err
    assert not (out / "report.csv").exists()
    assert cli.main(["report", str(out), "--allow-edited"]) == 0
    assert "warning:" in capsys.readouterr().err and "edited and allowed" in (out / "report.md").read_text()
    assert pd.read_csv(out / "report.csv")["test_success_rate_mean"].iloc[0] == pytest.approx(0.95 / 2)



def test_tune_chooses_the_axis_value_of_the_best_mean_validation_success_per_configuration_of_the_others(grid,
                                                                                                       capsys):
    out, _ = grid  # mechanics only: the axis tuned here is the human's epsilon, per algo
    assert cli.main(["report", str(out), "--tune", "human.epsilon"]) == 0
    capsys.readouterr()
    best = pd.read_csv(out / "report_tuned.csv")
    runs, _ = report_mod.run_rows(out)
    assert sorted(best.algo) == ["dqn", "pvp"] and set(best.n_runs) == {2}
    for _, row in best.iterrows():
        mine = runs[runs.algo == row.algo]
        means = mine.groupby("human.epsilon").val_success.mean()
        expected = means.index[means.to_numpy() == means.max()].min()  # a tie: the first in sorted order
        assert row["human.epsilon"] == expected
        chosen = mine[mine["human.epsilon"] == expected]
        assert row.selected_success_mean == pytest.approx(chosen.selected_success.mean())
        assert row.validation == ", ".join(f"{v}: {m:.3g}" for v, m in means.items())
        held = []  # leave one seed out: each seed at the value its other seeds choose
        for seed in sorted(set(mine.seed)):
            rest = mine[mine.seed != seed].groupby("human.epsilon").val_success.mean()
            value = rest.index[rest.to_numpy() == rest.max()].min()
            held.append(mine[(mine.seed == seed) & (mine["human.epsilon"] == value)].selected_success.iloc[0])
        assert row.held_out_success == pytest.approx(sum(held) / len(held))
        assert len(row.held_out_choices.split(", ")) == 2
    assert "chosen on validation" in (out / "report_tuned.md").read_text()
    assert "held_out_choices" in (out / "report_tuned.md").read_text()


def test_tune_on_a_key_that_is_not_an_axis_names_the_axes(grid, capsys):
    out, _ = grid
    assert cli.main(["report", str(out), "--tune", "learner.lr"]) == 2
    assert "--tune learner.lr: not an axis of the sweep (its axes: human.epsilon)" in capsys.readouterr().err
