"""runlog/atomic.py: the temporary file a killed writer leaves is found, and nothing else is."""

import errno
import os
import subprocess
import sys

import pytest

from runlog.atomic import leftover_temporaries, remove_leftover_temporaries, write_text
from runlog.steplog import StepLogWriter


def test_the_temporary_file_of_a_killed_write_is_a_leftover_and_a_persons_files_are_not(tmp_path):
    kill_at_rename = ("import os, sys, runlog.atomic as a; a.os.replace = lambda *_: os._exit(9); "
                      "a.write_text(sys.argv[1], 'new')")
    proc = subprocess.run([sys.executable, "-c", kill_at_rename, str(tmp_path / "summary.json")])
    assert proc.returncode == 9
    for name in ("summary.json", "notes.txt", ".notes.tmp", "draft.tmp", ".hidden"):
        (tmp_path / name).write_text("x")
    (tmp_path / ".dir.a1b2c3d4.tmp").mkdir()
    found = leftover_temporaries(tmp_path)
    assert len(found) == 1 and found[0].name.startswith(".summary.json.") and found[0].read_text() == "new"
    assert remove_leftover_temporaries(tmp_path) == [found[0].name]
    assert leftover_temporaries(tmp_path) == [] and (tmp_path / "notes.txt").exists()


def test_a_written_file_has_the_mode_a_new_file_would_have_under_the_umask(tmp_path):
    """Not mkstemp's private 0600: config.toml and summary.json of a shared results directory stay readable."""
    import os
    import stat

    from runlog import atomic

    mask = atomic._umask()
    for name, write in (("config.toml", lambda p: atomic.write_text(p, "x = 1\n")),
                        ("summary.json", lambda p: atomic.write_json(p, {"a": 1}))):
        path = tmp_path / name
        write(path)
        assert stat.S_IMODE(os.stat(path).st_mode) == 0o666 & ~mask
        with open(tmp_path / f"plain-{name}", "w"):
            pass
        assert stat.S_IMODE(os.stat(path).st_mode) == stat.S_IMODE(os.stat(tmp_path / f"plain-{name}").st_mode)


def test_a_full_disk_names_the_file_being_replaced(tmp_path, monkeypatch):
    path = tmp_path / "summary.json"
    write_text(path, "old")

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")  # as os.fsync raises it: no file name

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(OSError) as err:
        write_text(path, "new")
    assert err.value.errno == errno.ENOSPC and err.value.filename == str(path)
    assert path.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["summary.json"]


def test_a_full_disk_while_logging_steps_names_the_step_log(tmp_path, monkeypatch):
    log = StepLogWriter(tmp_path / "steps.csv", None)

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(OSError) as err:
        log.flush()
    assert err.value.filename == str(tmp_path / "steps.csv")
    monkeypatch.undo()
    log.close()
