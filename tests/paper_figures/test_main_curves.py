"""``main_curves`` beside the learning benchmark: its rows at the bench budgets and their verdicts."""

import pandas as pd

from paper_figures import bench_runs
from paper_figures.main_curves import _bench_rows


def _curves(values: dict[str, list[float]], task: str) -> pd.DataFrame:
    rows = [{"task": task, "algo": label, "seed": f"{label}-{i}", "step": step, "value": v * step / 30_000,
             "human_rate": 0.2} for label, vs in values.items() for i, v in enumerate(vs) for step in (15_000, 30_000)]
    return pd.DataFrame(rows)


def test_bench_rows_compare_final_success_and_can_say_no():
    learning = _curves({"pvp bench 30K": [0.9, 0.88, 0.92], "td3 bench 30K": [0.2, 0.3, 0.25],
                        "td3 bench 300K": [0.95]}, "highway")
    rows = {r["budget"]: r for r in _bench_rows(learning)}
    same = rows["bench: PVP 30K x 3 seeds, RL 30K x 3"]
    assert same["PVP vs RL (95 % CIs)"] == "better" and same["verdict (PVP above RL)"] == "reproduces"
    assert same["PVP final test success"].startswith("0.90")  # the last evaluation, not the first
    larger = rows["bench: PVP 30K x 3 seeds, RL 300K x 1"]
    assert larger["PVP vs RL (95 % CIs)"] == "lower (1 seed)" and larger["verdict (PVP above RL)"] == "does not"


def test_the_committed_learning_runs_are_read():
    frame = bench_runs.bench_learning_curves()
    runs = bench_runs.learning_runs(bench_runs.MAIN_SUITES)
    for (task, label), g in runs.groupby(["task", "label"]):
        got = frame[(frame.task == task) & (frame.algo == label)]
        assert set(got.seed) == {name.split("/")[-1] for name in g.name}, (task, label)
