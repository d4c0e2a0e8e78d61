"""runlog.compare: two seals of one config set side by side, and where two logs part."""

from __future__ import annotations

from runlog.compare import COMPARED, compare_files, first_difference
from runlog.manifest import FILES


def _sealed(**files: dict) -> dict:
    return {FILES: files}


def test_compare_files_names_each_recorded_file_same_or_differing_with_both_digests():
    original = _sealed(**{"steps.csv": {"rows": 3, "sha256": "a" * 64}, "weights.pt": {"tensors_sha256": "b" * 64},
                          "config.toml": {"sha256": "c" * 64}})
    again = _sealed(**{"steps.csv": {"rows": 3, "sha256": "a" * 64}, "weights.pt": {"tensors_sha256": "d" * 64},
                       "config.toml": {"sha256": "e" * 64}})
    got = {name: (same, what) for name, same, what in compare_files(original, again)}
    assert set(got) == {"steps.csv", "weights.pt"}  # config.toml is the input, not compared; unrecorded files skipped
    assert got["steps.csv"] == (True, "3 rows, SHA-256 aaaaaaaaaaaa…")
    same, what = got["weights.pt"]
    assert not same and "dddddddddddd" in what and "the run sealed tensors SHA-256 bbbbbbbbbbbb" in what


def test_compare_files_reports_a_file_the_second_run_did_not_write():
    original = _sealed(**{"best.pt": {"tensors_sha256": "b" * 64}})
    [(name, same, what)] = compare_files(original, _sealed())
    assert (name, same) == ("best.pt", False) and what.startswith("not written")


def test_compared_files_are_the_logs_and_weights_a_run_must_repeat():
    assert COMPARED == ("steps.csv", "eval.csv", "weights.pt", "best.pt")


def test_first_difference_numbers_the_first_differing_line_from_one(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    a.write_text("h\n1\n2\n3\n")
    b.write_text("h\n1\n9\n3\n")
    assert first_difference(a, b) == 3
    b.write_text(a.read_text())
    assert first_difference(a, b) is None


def test_first_difference_counts_a_file_that_ends_first(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    a.write_text("h\n1\n")
    b.write_text("h\n1\n2\n")
    assert first_difference(a, b) == 3
    assert first_difference(b, a) == 3
