"""The per-step log: its columns are the step record's, and they are what the analysis package reads."""

from analysis.runs import BOUND_COLUMNS, STEP_COLUMNS
from runlog.schema import RECORD_KEYS
from runlog.steplog import BASE_COLUMNS, columns


def test_the_log_holds_every_record_key_but_the_bookkeeping_ones():
    assert set(BASE_COLUMNS) - {"step", "episode"} <= set(RECORD_KEYS)


def test_the_log_has_every_column_the_analysis_requires():
    # analysis/ does not import pvp_hitl (it reads run directories), so the two lists are kept apart
    assert set(STEP_COLUMNS) | set(BOUND_COLUMNS) <= set(columns(None)) & set(columns(2))
