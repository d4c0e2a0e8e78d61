"""``python -m paper_figures --quick`` makes every artefact: its files exist and its tables carry the
paper's columns beside ours (the CI run of issue 21)."""

import json
import re

import pandas as pd
import pytest
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure
from matplotlib.quiver import Quiver
from matplotlib.text import Text

from paper_figures import FIGURES

FILES = {
    "main_curves": ["main_curves.csv", "main_curves.md", "main_curves.png", "main_curves.pdf",
                    "main_curves_profile.png", "main_curves_band.csv"],
    "table_methods": ["table_methods.csv", "table_methods.md", "table_methods.png", "table_methods.pdf"],
    "table_ablations": ["table_ablations.csv", "table_ablations.md", "table_ablations.png", "table_ablations.pdf"],
    "table_devices": ["table_devices.csv", "table_devices.md", "table_devices.png", "table_devices.pdf"],
    "proxy_values": ["proxy_values.csv", "proxy_values.md", "proxy_values.png", "proxy_values.pdf"],
    "trajectories": ["trajectories.csv", "trajectories.md", "trajectories.png", "trajectories.pdf"],
    "bound": ["bound_sweep.csv", "bound_verdicts.csv", "bound_verdicts.md", "bound_delay.png", "bound_delay.pdf"],
    "minigrid": ["minigrid.csv", "minigrid.md", "minigrid.png", "minigrid.pdf"],
    "human_sweep": ["human_sweep.png", "human_sweep.pdf", "human_sweep.csv", "human_sweep.md",
                    "human_sweep_verdicts.csv", "human_sweep_verdicts.md", "human_sweep_bound.csv",
                    "human_sweep_runs.csv", "human_sweep_share.png", "human_sweep_share.csv",
                    "human_sweep_tuned.csv", "human_sweep_tuned_verdicts.csv"],
    "metadrive_table1": ["metadrive_table1.md", "metadrive_table1.csv", "metadrive_table1.png", "metadrive_table1.pdf"],
}


DRAWN: dict[str, Figure] = {}  # every figure the quick run saved, by file name


@pytest.fixture(scope="module")
def quick(quick_tier):
    """The quick tier's output directory (conftest's session fixture: made once, also read by other tests)."""
    out, _, drawn = quick_tier
    DRAWN.update(drawn)
    return out


def _texts(fig: Figure) -> list[str]:
    """Every text of a figure: its title, the axes' titles and labels, legends, annotations."""
    return [t.get_text() for t in fig.findobj(Text)]


def test_every_artefact_is_registered_and_made(quick):
    assert set(FILES) == set(FIGURES)
    manifest = json.loads((quick / "manifest.json").read_text())
    assert set(manifest) == set(FIGURES) and all(m["tier"] == "quick" for m in manifest.values())
    for name, files in FILES.items():
        for f in files:
            assert (quick / f).stat().st_size > 0, f"{name}: {f} missing or empty"


def test_tables_carry_the_papers_columns_beside_ours(quick):
    methods = pd.read_csv(quick / "table_methods.csv")
    for col in ("Human Data Usage (rate)", "Total Data Usage", "Total Safety Cost (crashes)", "Test Episodic Return",
                "Test Episodic Safety Cost", "Test Success Rate"):
        assert col in methods.columns and f"paper: {col}" in methods.columns
    pvp = methods[(methods.task == "highway") & (methods.method == "pvp")].iloc[0]
    assert float(pvp["paper: Test Success Rate"]) == 0.857  # the paper's MetaDrive PVP row, beside ours
    assert set(methods[methods.task == "highway"].method) >= {"sac", "ppo", "td3", "sac-lag", "bc", "hg-dagger", "iwr",
                                                              "haco", "pvp-no-td", "pvp-reward", "pvp", "expert"}
    assert methods.budget.str.contains("not run in quick mode").any()  # MetaDrive's other rows, said so
    ablations = pd.read_csv(quick / "table_ablations.csv")
    assert {"human data", "route completion", "success", "paper: human data", "paper: route completion",
            "paper: success"} <= set(ablations.columns)
    assert set(ablations.method) == {"pvp", "pvp-no-bb", "pvp-no-nb", "pvp-cql", "pvp-no-td", "pvp-reward"}
    devices = pd.read_csv(quick / "table_devices.csv")
    assert set(devices.device) == {"wheel", "gamepad", "keyboard", "none"}
    assert {"test success", "paper: success", "paper: human data (rate)"} <= set(devices.columns)
    assert "paper's claim" in pd.read_csv(quick / "main_curves.csv").columns
    assert set(pd.read_csv(quick / "minigrid.csv").task) == {"minigrid-empty", "minigrid-tworoom",
                                                               "minigrid-fourroom"}


def test_every_figure_is_a_png_and_a_pdf_in_the_manifest(quick):
    manifest = json.loads((quick / "manifest.json").read_text())
    for name, entry in manifest.items():
        pngs = [f for f in entry["files"] if f.endswith(".png")]
        assert pngs and all(f[:-4] + ".pdf" in entry["files"] for f in pngs), name


def test_figures_are_titled_in_words_and_say_what_their_bands_are(quick):
    """Issue 34, point 6: no tex label on a figure; a figure with a shaded band says what the band is."""
    assert set(DRAWN) >= {f for files in FILES.values() for f in files if f.endswith(".png")}
    for name, fig in DRAWN.items():
        texts = _texts(fig)
        assert not [t for t in texts if re.search(r"\b(fig|figure|tab|table):[a-z]", t)], name
        if any(isinstance(a, PolyCollection) and not isinstance(a, Quiver) for ax in fig.axes for a in ax.collections):
            assert any("shaded" in t for t in texts), name


def test_the_quick_tiers_runs_are_seen_beside_the_committed_bench_curves(quick):
    """Highway's quick runs (150 steps) beside the 30K bench curves: a log step axis and bold markers."""
    top = next(ax for ax in DRAWN["main_curves.png"].axes if ax.get_title().startswith("highway"))
    assert top.get_xscale() == "log"
    ours = [ln for ln in top.get_lines() if "quick tier" in ln.get_label()]
    assert ours and all(ln.get_markersize() >= 6 for ln in ours)
