"""The paper's numbers (paper_figures/paper_numbers.py) hang together as the paper's tables do: a human-data rate is
human data over total data, the device table's keyboard rows are Table 1's, and every fallback names a table
that holds the row."""

import pytest

from paper_figures import paper_numbers as pn

ROWS = [*pn.TABLE_METHODS.items(), *pn.TABLE_DEVICES.items()]


@pytest.mark.parametrize(("key", "row"), [(k, r) for k, r in ROWS if r["rate"] is not None and r["total_data"]])
def test_each_rate_is_its_human_data_over_its_total_data_to_the_papers_two_digits(key, row):
    assert row["rate"] == pytest.approx(row["human_data"] / row["total_data"], abs=0.01), key


@pytest.mark.parametrize("algo", ["haco", "pvp"])
def test_the_keyboard_rows_of_the_device_table_are_table_1s(algo):
    device, methods = pn.TABLE_DEVICES[("keyboard", algo)], pn.TABLE_METHODS[algo]
    for key in ("human_data", "rate", "total_data", "safety_cost", "return", "cost", "success"):
        assert device[key] == pytest.approx(methods[key], abs=1.0 if key == "safety_cost" else 0.01), key


def test_every_row_has_the_columns_of_its_table_and_rates_in_zero_one():
    for rows, columns in [(pn.TABLE_METHODS, {"method", "human_data", "rate", "total_data", "safety_cost", "return",
                                              "cost", "success"}),
                          (pn.TABLE_ABLATIONS, {"method", "human_data", "route_completion", "success"})]:
        for key, row in rows.items():
            assert columns <= set(row), key
            assert all(0 <= row[k] <= 1 for k in ("rate", "success", "route_completion") if row.get(k) is not None)
    assert pn.TABLE_METHODS["expert"]["method"] == "Human Demo." and pn.TABLE_METHODS["pvp"]["success"] == 0.857
    assert pn.TABLE_ABLATIONS["pvp"]["success"] == 0.73


def test_the_fallbacks_name_tables_holding_the_missing_rows():
    labels = {pn.TABLE_METHODS_LABEL: pn.TABLE_METHODS, pn.TABLE_ABLATIONS_LABEL: pn.TABLE_ABLATIONS}
    for algo, label in pn.ABLATION_FALLBACK.items():
        assert algo not in pn.TABLE_ABLATIONS and algo in labels[label]
