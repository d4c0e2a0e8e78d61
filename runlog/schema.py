"""The step record and the ``steps.csv`` columns, declared once (docs/design.md, "The data flow of one step").

:data:`RECORD_KEYS` are the keys of the record the shared-control step returns (``info`` of the
novice env, ``infos`` of the AEC env). A row of ``steps.csv`` is ``step, episode`` followed by the
record's scalar fields (:data:`SCALAR_COLUMNS`) and its actions: one column per actor for a discrete
task, one per actor and dimension (``action_novice_0, …``) for a continuous one.
"""

from __future__ import annotations

#: Indicator fields (written as 0/1).
INDICATORS: tuple[str, ...] = (
    "intervene", "takeover_start", "violation_novice", "violation_human", "violation_behavior",
    "terminated", "truncated", "success",
)
#: The three actions of a step: the novice's proposal a_n, the human's a_h and the applied a.
ACTIONS: tuple[str, ...] = ("action_novice", "action_human", "action_behavior")
#: Every key of a step record, in order.
RECORD_KEYS: tuple[str, ...] = (
    "t", "intervene", "takeover_start", "violation_novice", "violation_human", "violation_behavior",
    "reward", "cost", "success", "route_completion", "terminated", "truncated", *ACTIONS,
)
#: The scalar columns of ``steps.csv`` after ``step, episode`` (route_completion stays in the record only).
SCALAR_COLUMNS: tuple[str, ...] = (
    "t", "intervene", "takeover_start", "violation_novice", "violation_human", "violation_behavior",
    "reward", "cost", "terminated", "truncated", "success",
)
#: The columns of ``steps.csv`` before the action columns.
BASE_COLUMNS: tuple[str, ...] = ("step", "episode", *SCALAR_COLUMNS)
#: The indicator columns the bound needs.
BOUND_COLUMNS: tuple[str, ...] = ("intervene", "violation_novice", "violation_human", "violation_behavior")


def action_columns(action_dim: int | None) -> list[str]:
    """Action column names: one per actor for a discrete task (``action_dim=None``), else one per dimension."""
    if action_dim is None:
        return list(ACTIONS)
    return [f"{name}_{i}" for name in ACTIONS for i in range(action_dim)]


def columns(action_dim: int | None) -> list[str]:
    """All columns of ``steps.csv``."""
    return [*BASE_COLUMNS, *action_columns(action_dim)]
