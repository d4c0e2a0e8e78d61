"""The sweep index (pvp_hitl.sweeps.index): an index of another schema is a named error, not a traceback."""

import sqlite3

import pytest

from pvp_hitl import cli
from pvp_hitl.sweeps.index import Index


def _foreign(out):
    out.mkdir()
    db = sqlite3.connect(out / "index.sqlite")
    db.execute("CREATE TABLE runs (id TEXT PRIMARY KEY, status TEXT)")
    db.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
    db.commit()
    db.close()
    return out / "index.sqlite"


@pytest.mark.parametrize("readonly", [False, True])
def test_an_index_with_another_schema_is_refused_naming_the_file_and_columns(tmp_path, readonly):
    path = _foreign(tmp_path / "out")
    with pytest.raises(ValueError, match=rf"the sweep index {path} is not one pvp-hitl writes \(table runs lacks "
                                         r"config, axes, attempts, \.\.\.\)"):
        Index(path, readonly=readonly)


def test_report_and_sweep_over_a_foreign_index_are_one_line_exit_2(tmp_path, capsys):
    path = _foreign(tmp_path / "out")
    spec = tmp_path / "spec.toml"
    spec.write_text('[base]\ntask = "minigrid-empty"\nsteps = 50\n[axes]\nseed = [0]\n')
    assert cli.main(["report", str(path.parent)]) == 2
    assert cli.main(["sweep", str(spec), "--out", str(path.parent), "--no-progress"]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 2 and all(f"the sweep index {path} is not one pvp-hitl writes" in line for line in lines)
