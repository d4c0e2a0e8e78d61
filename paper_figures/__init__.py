"""Scripts that regenerate the paper's figures and tables by running the code.

``python -m paper_figures [--quick] [--out DIR] [NAME ...]`` runs them all (or the named ones);
each module has a ``make(out: Path, quick: bool) -> list[Path]`` that writes its files and returns
their paths.
"""

FIGURES = {
    "bound_sweep": "paper_figures.bound_sweep",
    "learning_curves": "paper_figures.learning_curves",
}
