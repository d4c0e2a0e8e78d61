"""The MiniGrid figure's table (paper_figures/minigrid.py) from given curves: final success of PVP and DQN per task,
the first step PVP's mean reaches 0.9, and the verdict against the paper's claim."""

import pandas as pd

from paper_figures import _common as c
from paper_figures import minigrid


def curves() -> pd.DataFrame:
    """Three seeds: PVP solves empty (its mean exactly 0.9 at step 200) and tworoom only partly, DQN fails; no
    fourroom runs."""
    rows = []
    for seed in range(3):
        for step, pvp_empty, pvp_two in [(100, 0.5, 0.2), (200, 0.85 + seed / 20, 0.5), (300, 1.0, 0.6 + seed / 50)]:
            rows += [{"task": "minigrid-empty", "algo": "pvp", "step": step, "seed": seed, "value": pvp_empty,
                      "human_rate": 0.3},
                     {"task": "minigrid-empty", "algo": "dqn", "step": step, "seed": seed, "value": seed / 50,
                      "human_rate": 0.0},
                     {"task": "minigrid-tworoom", "algo": "pvp", "step": step, "seed": seed, "value": pvp_two,
                      "human_rate": 0.2},
                     {"task": "minigrid-tworoom", "algo": "dqn", "step": step, "seed": seed, "value": 0.0,
                      "human_rate": 0.0}]
    return pd.DataFrame(rows)


def test_the_table_and_notes_say_per_task_whether_pvp_solves_it_and_beats_dqn(tmp_path, monkeypatch):
    monkeypatch.setattr(c, "run_grid", lambda task, algos, level, runs_dir: pd.DataFrame({"dir": [], "status": []}))
    monkeypatch.setattr(c, "curves", lambda dirs: curves())
    monkeypatch.setattr(c, "commit", lambda: "abc123")
    paths = minigrid.make(tmp_path, quick=True)
    assert {p.name for p in paths} >= {"minigrid.csv", "minigrid.md", "minigrid.png"}
    table = pd.read_csv(tmp_path / "minigrid.csv", keep_default_na=False).set_index("task")
    assert list(table.index) == list(minigrid.TASKS)
    assert table.loc["minigrid-empty", "PVP vs DQN"] == "better"
    assert table.loc["minigrid-empty", "PVP mean success >= 0.9 first at step"] == "200"
    assert table.loc["minigrid-tworoom", "PVP mean success >= 0.9 first at step"] == "never"
    assert table.loc["minigrid-fourroom", "PVP vs DQN"] == "n/a"  # no runs at all
    md = (tmp_path / "minigrid.md").read_text()
    assert "minigrid-empty: PVP 1.00 vs DQN 0.02 (better) -> reproduces" in md
    assert "minigrid-tworoom: PVP 0.62 vs DQN 0.00 (better) -> partly (PVP better, not solved)" in md
    assert "does not reproduce at this budget" in md and "commit abc123" in md and "quick tier" in md
