"""The bound-sweep figure is produced by running the code, and shows what the analysis predicts."""

import pandas as pd

from paper_figures import bound_sweep


def test_bound_sweep_writes_figures_and_shows_delay_breaking_the_nominal_bound(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(bound_sweep, "GRID", {"delay": [0, 2]})
    paths = bound_sweep.make(tmp_path, quick=True)
    assert "bound sweep" in capsys.readouterr().err  # a progress bar over the figure's work
    assert (tmp_path / "bound_delay.png").stat().st_size > 10_000 and (tmp_path / "bound_delay.pdf").exists()
    table = pd.read_csv(tmp_path / "bound_sweep.csv")
    assert set(paths) == {tmp_path / n for n in ("bound_delay.png", "bound_sweep.csv", "bound_verdicts.csv",
                                                  "bound_verdicts.md")}
    delayed = table[table.delay == 2]
    assert (delayed.tight_verdict == "violated").all()  # κ = 0 nominally, but the delay lets violations through
    assert (delayed.tight_attributed_to == "kappa").all()
    assert (table[table.delay == 0].tight_verdict != "violated").all()
    verdicts = pd.read_csv(tmp_path / "bound_verdicts.csv").set_index("value")  # one row per swept value
    assert verdicts.loc[2, "tight verdicts"] == f"violated {len(delayed)}"
    assert "violated" not in verdicts.loc[0, "tight verdicts"]
