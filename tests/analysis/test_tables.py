"""analysis.tables.markdown: every Markdown table of the project, through pandas' to_markdown (tabulate)."""

import pandas as pd

from analysis.tables import markdown


def test_markdown_is_a_padded_pipe_table_without_index_and_with_empty_missing_cells():
    md = markdown(pd.DataFrame({"a": [1, None], "b": ["x", "y"]}))
    assert md.splitlines() == ["| a   | b   |", "|:----|:----|", "| 1.0 | x   |", "|     | y   |"]


def test_cells_keep_the_text_they_were_given():
    md = markdown(pd.DataFrame({"success": ["0.10", "0.50 [0.30, 0.70]"], "seeds": ["0 1", "007"]}))
    assert "0.10" in md and "007" in md and "0.50 [0.30, 0.70]" in md  # no number re-formatting


def test_paper_figures_write_their_tables_with_it():
    from paper_figures import _common as c

    assert c.markdown_table is markdown
