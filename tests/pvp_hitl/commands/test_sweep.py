"""``pvp-hitl sweep``'s errors: a bad spec, an --out that is a file or read-only: one line, exit 2 (the sweep itself:
tests/pvp_hitl/sweeps/)."""

from pvp_hitl import cli
from tests.pvp_hitl.sweeps.tiny import toml_spec


def test_cli_reports_a_bad_spec_with_exit_code_2(tmp_path, capsys):
    path = tmp_path / "spec.toml"
    toml_spec(path, {"human.epsilom": [0.1]})
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    assert "human.epsilom" in capsys.readouterr().err


def test_sweep_out_that_is_a_file_or_read_only_is_one_line_exit_2(tmp_path, capsys, monkeypatch):
    path = toml_spec(tmp_path / "spec.toml", {"seed": [0]})
    (tmp_path / "afile").write_text("x")
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "afile"), "--no-progress"]) == 2
    assert capsys.readouterr().err == f"pvp-hitl sweep: error: ENOTDIR: Not a directory ({tmp_path / 'afile'}/runs)\n"
    import errno
    from pathlib import Path

    def read_only(self, *args, **kwargs):
        raise OSError(errno.EROFS, "Read-only file system", str(self))

    monkeypatch.setattr(Path, "mkdir", read_only)
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "ro"), "--no-progress"]) == 2
    assert capsys.readouterr().err == f"pvp-hitl sweep: error: EROFS: Read-only file system ({tmp_path / 'ro'}/runs)\n"
