"""The runs of MetaDrive's Table 1 study (issue 30): read from real run files, grouped by protocol, intervals."""

import json
import tomllib
from pathlib import Path

import pytest
import tomli_w

from paper_figures.metadrive_runs import group_table, planned, read_study, table1_rows


def test_the_quick_runs_are_read_with_their_protocols_and_three_statistics(metadrive_quick):
    _, dirs = metadrive_quick
    runs, notes = read_study(dirs)
    assert notes == []
    assert sorted(zip(runs.protocol, runs.algo, strict=True)) == [("authors", "hg-dagger"), ("authors", "pvp"),
                                                               ("idm-guard", "pvp")]
    for _, r in runs.iterrows():
        s = json.loads((Path(r.dir) / "summary.json").read_text())
        assert r.final == s["final_eval"]["success_rate"] and r.val_selected == s["best_eval"]["success_rate"]
        assert r.best_on_test == s["best_on_test"]["success_rate"] and r.human_steps == s["human_steps"]
        assert r.snapshots == 2 and r.episodes == 1 and r.cost_steps == s["total_safety_cost"]
        assert r.eval_bound_s == pytest.approx(s["wall_time"] / 2)  # in-process evaluation: wall / snapshots
        assert s["evaluations"] == 2 and r.eval_s == pytest.approx(s["eval_wall_time"] / 2)
        assert 0 < r.eval_s < r.eval_bound_s  # measured: less than the bound that includes training


def test_the_three_statistics_are_the_summarys_final_val_selected_and_best_on_test(tmp_path, md_templates, md_clone,
                                                                                      md_scores_of):
    md_clone(md_templates["authors"], tmp_path / "a", summary=md_scores_of(test=0.7, val=0.5, final=0.3, rate=0.25))
    r = read_study([tmp_path / "a"])[0].iloc[0]
    assert (r.final, r.val_selected, r.best_on_test, r.human_rate, r.human_steps) == (0.3, 0.5, 0.7, 0.25, 15)
    assert (r.val_step, r.test_step) == (30, 30)
    row = table1_rows([tmp_path / "a"]).iloc[0]  # the other tables show the final checkpoint
    assert (row.test_success_rate, row.label) == (0.3, "pvp (study 60 steps, authors human)")


def test_runs_are_grouped_by_the_protocol_their_config_names(tmp_path, md_templates, md_clone, md_scores_of):
    t, scores = md_templates, md_scores_of
    for seed in (0, 1):
        md_clone(t["authors"], tmp_path / f"authors-{seed}", seed=seed, summary=scores(0.5 + seed / 10))
    md_clone(t["idm-guard"], tmp_path / "idm", summary=scores(0.9))
    md_clone(t["authors"], tmp_path / "td3", algo="td3", summary=scores(0.1, rate=0.0))
    other = md_clone(t["authors"], tmp_path / "other", summary=scores(0.2))
    cfg = tomllib.loads((other / "config.toml").read_text())
    cfg["task_options"]["teacher"] = "idm-guard"  # the authors' rule on our teacher: no protocol
    (other / "config.toml").write_text(tomli_w.dumps(cfg))
    runs, _ = read_study(sorted(tmp_path.iterdir()))
    table = group_table(runs).set_index(["protocol", "algo"])
    assert list(table.index) == [("authors", "pvp"), ("idm-guard", "pvp"), ("none", "td3"), ("other", "pvp")]
    assert table.loc[("authors", "pvp"), ["n", "seeds"]].tolist() == [2, "0 1"]
    assert table.loc[("authors", "pvp"), "best_on_test_mean"] == pytest.approx(0.55)
    assert table.loc[("idm-guard", "pvp"), "best_on_test_mean"] == pytest.approx(0.9)


def test_unfinished_stopped_and_repeated_runs_are_left_out_with_a_note(tmp_path, md_templates, md_clone):
    src = md_templates["authors"]
    md_clone(src, tmp_path / "cut", summary={"total_steps": 30})
    md_clone(src, tmp_path / "stopped", summary={"stopped_by": "SIGTERM"})
    a = md_clone(src, tmp_path / "a")
    b = md_clone(src, tmp_path / "b")
    (b / "summary.json").write_text((a / "summary.json").read_text())  # the same digest
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "config.toml").write_text("not = [toml")
    runs, notes = read_study([tmp_path / n for n in ("a", "b", "cut", "stopped", "bad")])
    assert len(runs) == 1
    assert [n.split(":")[0] for n in notes] == ["b", "cut", "stopped", "bad"]
    assert "unfinished (30 of 60 steps" in notes[1] and "stopped by SIGTERM" in notes[2]


def test_the_plan_lays_out_every_row_and_rows_without_runs_are_not_run(metadrive_quick):
    runs, _ = read_study(metadrive_quick[1])
    runs = runs[runs.algo != "pvp"]
    table = group_table(runs.assign(steps=40_000), planned()).set_index(["protocol", "algo"])
    assert table.loc[("authors", "pvp"), ["planned", "n", "status"]].tolist() == [3, 0, "not run"]
    assert table.loc[("idm-guard", "pvp"), "planned"] == 3 and table.loc[("authors", "haco"), "planned"] == 2
    assert table.loc[("none", "td3"), "planned"] == 2 and table.loc[("authors", "bc"), "steps"] == 30_000
    assert table.loc[("authors", "hg-dagger"), ["n", "status"]].tolist() == [1, "runs"]
    assert set(table.index.get_level_values("algo")) == {"pvp", "pvp-released", "haco", "hg-dagger", "iwr", "bc",
                                                          "td3"}
