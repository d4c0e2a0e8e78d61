"""Atomic writes (runlog.atomic): a failure keeps the old file, and an OSError names the file it was writing."""

import errno
import os

import pytest

from runlog.atomic import write_text
from runlog.steplog import StepLogWriter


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
