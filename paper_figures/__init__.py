"""Scripts that regenerate the paper's figures and tables by running the code.

``python -m paper_figures [--quick | --full] [--out DIR] [NAME ...]`` makes them all (or the named ones);
each module has a ``make(out: Path, quick: bool = False, full: bool = False) -> list[Path]`` that runs what
it needs through the sweep engine (:mod:`paper_figures._common`), writes its files and returns their paths.
The committed results, with their commands and verdicts: ``paper_figures/results/README.md``.
"""

from pvp_hitl import _blas  # noqa: F401 - before numpy: the BLAS kernel of the runs it trains (pvp_hitl/_blas.py)

FIGURES = {
    "main_curves": "paper_figures.main_curves",
    "table_methods": "paper_figures.table_methods",
    "table_ablations": "paper_figures.table_ablations",
    "table_devices": "paper_figures.table_devices",
    "proxy_values": "paper_figures.proxy_values",
    "trajectories": "paper_figures.trajectories",
    "bound": "paper_figures.bound_sweep",
    "minigrid": "paper_figures.minigrid",
    "human_sweep": "paper_figures.human_sweep",
    "metadrive_table1": "paper_figures.metadrive_table1",
}
