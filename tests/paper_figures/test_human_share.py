"""The human data over training (paper_figures/human_share.py): read from a run's human_share.csv, else cut
from its steps.csv, else the run is left out and counted."""

import pandas as pd
import pytest

from paper_figures.human_share import FILE, WINDOWS, first_and_last, report, run_share, share_points
from tests.analysis.analysis_logs import simulate_human

LABELS = {"pvp": "PVP", "hg-dagger": "HG-DAgger"}


def _share(shares: list[float]) -> pd.DataFrame:
    return pd.DataFrame({"step_end": [100 * (i + 1) for i in range(len(shares))], "human_share": shares,
                         "takeovers": 1, "human_violation": 0.25})


def _runs(tmp_path, shares: dict[tuple[str, int], list[float] | None]) -> pd.DataFrame:
    rows = []
    for (algo, seed), share in shares.items():
        d = tmp_path / f"{algo}-s{seed}"
        d.mkdir()
        if share is not None:
            _share(share).to_csv(d / FILE, index=False)
        rows.append({"dir": str(d), "task": "highway", "steps": 300, "algo": algo, "human": "σ 0.3", "seed": seed,
                     "uses_human": True, "order": ((("action_noise", 0.3, "σ 0.3"),))})
    return pd.DataFrame(rows)


def test_each_window_is_the_mean_over_seeds_and_the_table_gives_the_first_and_last(tmp_path):
    runs = _runs(tmp_path, {("pvp", 0): [0.6, 0.4, 0.2], ("pvp", 1): [0.8, 0.4, 0.3], ("hg-dagger", 0): None})
    points = share_points(runs)
    pvp = points[points.algo == "pvp"].sort_values("window")
    assert list(pvp.runs) == [2, 2, 2] and list(pvp.step_end) == [100, 200, 300]
    assert list(pvp.human_share_mean) == pytest.approx([0.7, 0.4, 0.25])
    assert pvp.human_share_low.iloc[0] == pytest.approx(0.6) and pvp.human_share_high.iloc[0] == pytest.approx(0.8)
    assert "hg-dagger" not in set(points.algo)  # neither a human_share.csv nor a steps.csv: left out
    table = first_and_last(points, LABELS)
    assert table.loc[0, "first tenth: human share"] == "0.70 [0.60, 0.80]"
    assert table.loc[0, "last tenth: human share"] == "0.25 [0.20, 0.30]" and table.loc[0, "last tenth: ε̂"] == "0.25"


def test_a_run_with_only_its_steps_csv_is_cut_into_the_windows_and_a_run_without_a_human_is_left_out(tmp_path):
    runs = _runs(tmp_path, {("pvp", 0): None, ("hg-dagger", 0): None})
    simulate_human(n_episodes=10, horizon=20, p_violate=0.4, kappa=0.2, seed=1).to_csv(
        tmp_path / "pvp-s0" / "steps.csv", index=False)
    share = run_share(tmp_path / "pvp-s0")
    assert len(share) == WINDOWS and share.step_end.iloc[-1] == 200
    runs.loc[1, "uses_human"] = False  # an RL baseline: no human data to follow
    files, text = report(runs, tmp_path / "out", "test", LABELS)
    assert {f.name for f in files} == {"human_sweep_share.png", "human_sweep_share.pdf", "human_sweep_share.csv"}
    assert text.startswith("1 of the 1 runs that learn from the human")
    written = pd.read_csv(tmp_path / "out" / "human_sweep_share.csv")
    assert list(written.human_share_mean) == pytest.approx(list(share.human_share)) and set(written.algo) == {"pvp"}
