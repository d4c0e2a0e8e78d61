"""Plots are written as PNG files and compute what they claim."""

from __future__ import annotations

import numpy as np
import pytest

from analysis.bound import check
from analysis.plots import _mean_std_on_grid, plot_bound_sweep, plot_intervention_rate, plot_learning_curves
from analysis.tables import reports_frame
from tests.analysis.analysis_logs import eval_frame, merged_config, simulate_human, write_run

PNG = b"\x89PNG\r\n\x1a\n"


def _is_png(path):
    data = path.read_bytes()
    return data[:8] == PNG and len(data) > 2000


@pytest.fixture
def sweep(tmp_path):
    dirs = []
    for eps in (0.0, 0.2, 0.4):
        for seed in (0, 1):
            df = simulate_human(n_episodes=30, horizon=20, p_violate=0.3, epsilon=eps, kappa=0.1, seed=seed)
            cfg = merged_config(seed=seed, human={"epsilon": eps, "kappa": 0.1}, learner={"gamma": 0.9})
            ev = eval_frame([100, 200, 300 + 50 * seed], [0.1, 0.3 + eps, 0.5 + eps])
            dirs.append(write_run(tmp_path / f"eps{eps}_s{seed}", df, config=cfg, eval_df=ev))
    return dirs


def test_bound_sweep_from_dirs_and_from_frame(tmp_path, sweep):
    assert _is_png(plot_bound_sweep(sweep, "epsilon", tmp_path / "a.png", n_resamples=100))
    frame = reports_frame([check(d, n_resamples=100) for d in sweep])
    assert _is_png(plot_bound_sweep(frame, "kappa", tmp_path / "out" / "b.png", logy=True))
    with pytest.raises(ValueError, match="no column"):
        plot_bound_sweep(frame, "temperature", tmp_path / "c.png")
    with pytest.raises(ValueError, match="PNG"):
        plot_bound_sweep(frame, "epsilon", tmp_path / "c.pdf")


def test_learning_curves_and_intervention_rate(tmp_path, sweep):
    assert _is_png(plot_learning_curves(sweep, tmp_path / "lc.png", group_by="epsilon"))
    assert _is_png(plot_learning_curves(sweep, tmp_path / "lc2.png", metric="episodic_return", group_by=None))
    with pytest.raises(ValueError, match="no column"):
        plot_learning_curves(sweep, tmp_path / "x.png", metric="nope")
    assert _is_png(plot_intervention_rate(sweep, tmp_path / "ir.png", window=50, group_by="epsilon"))
    assert _is_png(plot_intervention_rate(sweep[:1], tmp_path / "ir1.png", window=10))


def test_mean_std_on_grid():
    grid, mean, std = _mean_std_on_grid([(np.array([0.0, 2.0]), np.array([0.0, 2.0])),
                                         (np.array([0.0, 1.0, 3.0]), np.array([2.0, 2.0, 2.0]))])
    np.testing.assert_allclose(grid, [0, 1, 2, 3])
    np.testing.assert_allclose(mean, [1.0, 1.5, 2.0, 2.0])
    np.testing.assert_allclose(std, [np.sqrt(2), np.sqrt(0.5), 0.0, 0.0])
