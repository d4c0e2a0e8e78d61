"""The bound-sweep figure is produced by running the code, and shows what the analysis predicts."""

import pandas as pd

from analysis import plots
from paper_figures import bound_sweep


def test_bound_sweep_writes_figures_and_shows_delay_breaking_the_nominal_bound(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(bound_sweep, "GRID", {"delay": [0, 2]})
    drawn, save = [], plots._save
    monkeypatch.setattr(plots, "_save", lambda fig, path: drawn.append(fig) or save(fig, path))
    paths = bound_sweep.make(tmp_path, quick=True)
    assert "bound sweep" in capsys.readouterr().err  # a progress bar over the figure's work
    assert (tmp_path / "bound_delay.png").stat().st_size > 10_000 and (tmp_path / "bound_delay.pdf").exists()
    table = pd.read_csv(tmp_path / "bound_sweep.csv")
    assert set(paths) == {tmp_path / n for n in ("bound_delay.png", "bound_delay.pdf", "bound_sweep.csv",
                                                  "bound_verdicts.csv", "bound_verdicts.md")}
    delayed = table[table.delay == 2]
    assert (delayed.tight_verdict == "violated").all()  # κ = 0 nominally, but the delay lets violations through
    assert (delayed.tight_attributed_to == "kappa").all()
    assert (table[table.delay == 0].tight_verdict != "violated").all()
    verdicts = pd.read_csv(tmp_path / "bound_verdicts.csv").set_index("value")  # one row per swept value
    assert verdicts.loc[2, "tight verdicts"] == f"violated {len(delayed)}"
    assert "violated" not in verdicts.loc[0, "tight verdicts"]


def test_the_bound_figure_says_what_was_swept_on_what_and_its_lines_differ(tmp_path, monkeypatch):
    """Issue 34, point 6: task, novice, seeds and the other parameters on the figure; no two bound lines alike."""
    monkeypatch.setattr(bound_sweep, "GRID", {"kappa": [0.0, 0.2]})
    drawn, save = [], plots._save
    monkeypatch.setattr(plots, "_save", lambda fig, path: drawn.append(fig) or save(fig, path))
    bound_sweep.make(tmp_path, quick=True)
    (ax,) = drawn[0].axes
    assert "minigrid-tworoom, a random novice, 1 seed x 800 steps per value" in ax.get_title()
    lines = [ln for ln in ax.get_lines() if ln.get_label().startswith("(")]  # the four bounds
    assert len(lines) == 4 and len({(ln.get_color(), ln.get_linestyle(), ln.get_marker()) for ln in lines}) == 4
    widths = [ln.get_linewidth() for ln in lines]
    assert widths == sorted(widths, reverse=True)  # each later line thinner: one equal to another still shows
