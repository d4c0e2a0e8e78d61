"""runlog/schema.py: the step record and the steps.csv columns, declared once."""

from runlog.schema import ACTIONS, BASE_COLUMNS, BOUND_COLUMNS, INDICATORS, RECORD_KEYS, SCALAR_COLUMNS, columns


def test_a_discrete_tasks_columns_have_one_action_column_per_actor():
    assert columns(None) == [*BASE_COLUMNS, "action_novice", "action_human", "action_behavior"]


def test_a_continuous_tasks_columns_have_one_action_column_per_actor_and_dimension_actor_major():
    assert columns(2)[len(BASE_COLUMNS):] == ["action_novice_0", "action_novice_1", "action_human_0",
                                              "action_human_1", "action_behavior_0", "action_behavior_1"]


def test_every_scalar_column_and_action_is_a_record_key_and_route_completion_stays_in_the_record():
    assert set(SCALAR_COLUMNS) | set(ACTIONS) <= set(RECORD_KEYS)
    assert "route_completion" in RECORD_KEYS and "route_completion" not in SCALAR_COLUMNS
    assert BASE_COLUMNS[:2] == ("step", "episode") and len(set(columns(3))) == len(columns(3))


def test_the_bound_reads_only_indicator_columns():
    assert set(BOUND_COLUMNS) <= set(INDICATORS) <= set(SCALAR_COLUMNS)
