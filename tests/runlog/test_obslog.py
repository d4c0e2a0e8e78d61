"""runlog/obslog.py: observations appended row by row, read back in order, cut back to a checkpoint's count."""

import numpy as np
import pytest

from runlog.obslog import META, ObservationLog, read_observations, truncate_observations


def _write(out, rows, dtype=np.uint8, shape=(2, 3)):
    log = ObservationLog(out, dtype, shape)
    for k in rows:
        log.write(np.full(shape, k))
    log.close()
    return log


def test_rows_read_back_in_the_order_written_with_the_sidecars_dtype_and_shape(tmp_path):
    _write(tmp_path, [1, 2, 3])
    obs = read_observations(tmp_path)
    assert obs.shape == (3, 2, 3) and obs.dtype == np.uint8
    assert [int(o[0, 0]) for o in obs] == [1, 2, 3]


def test_a_reopened_log_appends_and_counts_the_rows_already_there(tmp_path):
    _write(tmp_path, [1, 2])
    log = _write(tmp_path, [7])
    assert log.rows == 3 and [int(o[1, 2]) for o in read_observations(tmp_path)] == [1, 2, 7]


def test_a_reopened_log_of_another_shape_or_dtype_is_refused_naming_the_sidecar(tmp_path):
    _write(tmp_path, [1])
    with pytest.raises(ValueError, match=f"{META} describes"):
        ObservationLog(tmp_path, np.float32, (2, 3))
    with pytest.raises(ValueError, match=f"{META} describes"):
        ObservationLog(tmp_path, np.uint8, (3, 2))


def test_truncation_keeps_the_first_rows_and_refuses_a_log_shorter_than_the_checkpoint(tmp_path):
    _write(tmp_path, [1, 2, 3, 4])
    truncate_observations(tmp_path, 2)
    assert [int(o[0, 0]) for o in read_observations(tmp_path)] == [1, 2]
    with pytest.raises(ValueError, match="holds 2 observations, the checkpoint 5: it was cut"):
        truncate_observations(tmp_path, 5)


def test_a_run_without_logged_observations_says_how_to_log_them(tmp_path):
    with pytest.raises(ValueError, match="run.log_observations = true"):
        read_observations(tmp_path)
