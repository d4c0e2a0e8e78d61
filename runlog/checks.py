"""The checks of one value of a run's configuration, each once: a probability, a count, a real, a choice.

Each returns the value in its canonical type or raises a ValueError that names ``name`` and the value.
They live here, torch-free and free of :mod:`pvp_hitl`, because both sides of the run-log contract use
them: :mod:`human_models.params` (the writer's ``[human]`` table) and :mod:`analysis` (its reader).
"""

from __future__ import annotations

import math
from numbers import Integral, Real
from typing import Any


def check_probability(name: str, value: Any) -> float:
    """``value`` as a float in [0, 1] (a real number, not a bool, not NaN), or ValueError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, Real) or math.isnan(value) or not 0 <= value <= 1:
        raise ValueError(f"{name} must be a probability in [0, 1], got {value!r}")
    return float(value)


def check_count(name: str, value: Any, minimum: int) -> int:
    """``value`` as an int ≥ ``minimum`` (an integer, not a bool), or ValueError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, Integral) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def check_real(name: str, value: Any, minimum: float, *, strict: bool = False) -> float:
    """``value`` as a finite float ≥ ``minimum`` (> with ``strict``), or ValueError naming ``name``."""
    bad = isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value)
    if bad or value < minimum or (strict and value == minimum):
        raise ValueError(f"{name} must be a finite number {'>' if strict else '>='} {minimum}, got {value!r}")
    return float(value)


def check_choice(name: str, value: Any, choices: tuple[str, ...]) -> str:
    """``value`` if it is one of ``choices``, or ValueError naming ``name`` and the value."""
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, choices))}, got {value!r}")
    return value


__all__ = ["check_choice", "check_count", "check_probability", "check_real"]
