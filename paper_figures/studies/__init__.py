"""Specs and drivers of the studies whose runs paper_figures reports (see README.md here)."""
