"""``table_methods`` beside the learning benchmark: the committed highway runs as rows, and their verdicts."""

import pandas as pd

from paper_figures import bench_runs, metadrive_runs
from paper_figures.table_methods import bench_verdicts, metadrive_40k, table_rows


def _bench(values: dict[str, list[tuple[float, float, float]]]) -> pd.DataFrame:
    """(test success, human steps, crash events) per seed and label."""
    return pd.DataFrame([{"algo": label, "seed": i, "test_success_rate": s, "human_data_usage": h,
                          "intervention_rate": h / 30_000, "crash_events": e, "total_data_usage": 30_000,
                          "test_episodic_return": 10.0, "test_episodic_cost": 0.0}
                         for label, runs in values.items() for i, (s, h, e) in enumerate(runs)])


def test_bench_verdicts_compare_success_human_data_and_crashes_and_can_say_no():
    bench = _bench({"pvp bench 30K": [(0.86, 5000, 0), (0.90, 4800, 0), (0.92, 5100, 0)],
                    "td3 bench 30K": [(0.28, 0, 369), (0.46, 0, 372), (0.64, 0, 370)],
                    "hg-dagger bench 30K": [(0.97, 9000, 0), (0.98, 9100, 0), (0.99, 8900, 0)]})
    got = bench_verdicts(bench, "highway", "pvp bench 30K")
    assert "highway (bench): pvp bench 30K vs td3 bench 30K: success better, training crashes better" in got
    assert "highway (bench): pvp bench 30K vs hg-dagger bench 30K: success worse, human data better" in got
    assert bench_verdicts(bench[bench.algo != "pvp bench 30K"], "highway", "pvp bench 30K") == []


def test_a_bench_row_carries_the_papers_numbers_of_its_method():
    bench = _bench({"iwr bench 30K": [(0.5, 9000, 0), (0.6, 9500, 0)]})
    (row,) = table_rows(bench, "highway", ["iwr bench 30K"], "30K steps (bench)")
    assert row["method"] == "iwr bench 30K" and row["seeds"] == "2"
    assert row["paper: Test Success Rate"] == "0.465"  # IWR's row of the paper's table
    assert row["Human Data Usage (rate)"].endswith("(0.31)")


def test_every_committed_highway_bench_run_is_read():
    frame = bench_runs.bench_highway_rows()
    runs = bench_runs.learning_runs()
    for label, g in runs[runs.task == "highway"].groupby("label"):
        present = {n.split("/")[-1] for n, d in zip(g.name, g.dir, strict=True) if (d / "summary.json").exists()}
        assert set(frame[frame.label == label].run) == present, label
    assert {"pvp bench 30K", "td3 bench 30K"} <= set(frame.label)  # committed since session 5


HIGH = [(1.0, 1.0, 0.20), (1.0, 0.95, 0.22)]
LOW = [(0.10, 0.10, 0.50), (0.15, 0.15, 0.56)]


def test_metadrive_40k_rows_come_from_the_study_where_it_has_runs(tmp_path, md_study):
    dirs = md_study(tmp_path, [("authors", "pvp", HIGH), ("authors", "pvp-released", LOW), ("authors", "haco", LOW),
                               ("none", "td3", [(0.0, 0.0, 0.0), (0.05, 0.05, 0.0)]), ("idm-guard", "pvp", LOW)])
    rows, notes = metadrive_40k(metadrive_runs.table1_rows(dirs))
    by = {r["method"]: r for r in rows}
    assert list(by) == [f"{a} (study 60 steps, {h})" for a, h in (("pvp", "authors human"), ("pvp-released",
                        "authors human"), ("haco", "authors human"), ("pvp", "idm-guard human"), ("td3", "no human"))]
    pvp = by["pvp (study 60 steps, authors human)"]
    assert (pvp["seeds"], pvp["Test Success Rate"], pvp["paper: Test Success Rate"]) == ("2", "1.00", "0.857")
    assert by["pvp-released (study 60 steps, authors human)"]["Human Data Usage (rate)"].endswith("(0.53)")
    assert by["td3 (study 60 steps, no human)"]["Human Data Usage (rate)"] == "–"
    shown = "metadrive (study, authors human): pvp (study 60 steps, authors human) vs"
    assert f"{shown} haco (study 60 steps, authors human): success better, human data better" in notes
    assert not any("idm-guard" in n for n in notes[1:])  # the ordering is the authors' protocol's


def test_without_study_runs_the_metadrive_40k_rows_are_the_bench_runs():
    rows, notes = metadrive_40k(pd.DataFrame())
    bench = bench_runs.bench_metadrive_rows()
    assert {r["method"] for r in rows} == {f"pvp (bench 40K, teacher {t})" for t in bench.teacher}
    assert len(notes) == len(bench)
