"""What a bound check (:func:`analysis.bound.check`) reads before it tests: the step log and the human's
parameters from a run directory, a :class:`~analysis.runs.Run` or a DataFrame; the notes on a human outside the
theorem's i.i.d. assumptions; and the horizon.

The tests need the range of a per-episode value, hence the horizon H (the time limit): ``horizon=``,
else the time limit a run directory records (``max_episode_steps`` of its summary.json, written since
issue #35), else the length of the log's truncated episodes (the time limit ends them), else none is
assumed (G = 1/(1 − γ), valid for any H, less powerful). ``horizon_source`` says which, and for a run
that records none (an earlier version's, or a killed one without a summary) that it records none.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
import pandas as pd

from analysis.runs import Run, check_gamma, load_run

__all__ = ["FROM_LOG", "NO_RECORD", "RECORDED", "imperfection_notes", "read_source", "resolve_horizon"]


def read_source(source: Any, gamma: float | None, epsilon: float | None, kappa: float | None,
                notes: list[str]) -> tuple[pd.DataFrame, str, float, float | None, float | None, Any, Any, dict]:
    """The step log and the parameters, from a run directory / Run or a DataFrame plus arguments."""
    if isinstance(source, pd.DataFrame):
        if gamma is None:
            raise ValueError("gamma is required when checking a DataFrame (no config to read it from)")
        return source, "<DataFrame>", check_gamma(gamma), epsilon, kappa, None, None, {}
    if not isinstance(source, Run | str | os.PathLike):
        raise TypeError(f"check() expects a run directory, a Run or a DataFrame, got {type(source).__name__}")
    run = source if isinstance(source, Run) else load_run(source)
    notes.extend(run.warnings)  # what could not be verified, or was edited and allowed
    human = run.human
    kind = human.get("kind", "simulated")
    if gamma is None:
        gamma = run.gamma
    if kind == "simulated":
        epsilon = human.get("epsilon") if epsilon is None else epsilon
        kappa = human.get("kappa") if kappa is None else kappa
    elif epsilon is None or kappa is None:
        notes.append(f"human kind is {kind!r}: its epsilon/kappa are unknown unless passed to check()")
    info = {k: run.config.get(k) for k in ("task", "algo", "seed", "steps") if k in run.config}
    info["verified_by"] = run.verified_by or None
    info["max_episode_steps"] = (run.summary or {}).get("max_episode_steps")  # the time limit a run records
    info.update({f"human_{k}": v for k, v in human.items() if not isinstance(v, dict | list)})
    return (run.steps, str(run.path), check_gamma(gamma), epsilon, kappa, human.get("delay"),
            human.get("profile") or None, info)


def imperfection_notes(info: dict[str, Any]) -> list[str]:
    """What the report says of a human outside the theorem's i.i.d. assumptions (``info``: the run's human_*)."""
    notes = []
    ends = [f"{k} -> {info[f'human_{k}_end']}" for k in ("kappa", "epsilon", "delay")
            if info.get(f"human_{k}_end") is not None]
    if ends:
        notes.append(f"fatigue ({', '.join(ends)}): the human's parameters change over the run; the verdict tests "
                     "the start values (outside the theorem's i.i.d. assumptions)")
    if info.get("human_lapse_length", 1) > 1:
        notes.append(f"lapse_length {info['human_lapse_length']}: misses come in lapses (not i.i.d.); steps, and "
                     "episodes a lapse spans, are dependent, so the intervals are optimistic")
    if info.get("human_no_brake"):
        notes.append("no_brake: the human's throttle is max(0, .); the oracle labels that action, so its effect is "
                     "in epsilon_eff")
    if info.get("human_takeover_rule", "oracle") != "oracle":
        notes.append(f"takeover_rule {info['human_takeover_rule']!r}: the human takes over on the expert's density, "
                     "not on C(s, a_n), so kappa does not describe its misses (see effective.kappa_eff)")
    return notes


RECORDED = "the run's time limit (summary.json max_episode_steps)"
FROM_LOG = "time limit (the length of the log's truncated episodes)"
NO_RECORD = "; the run records none (summary.json without max_episode_steps: an earlier version, or no summary yet)"


def resolve_horizon(steps: pd.DataFrame, lengths: np.ndarray, horizon: int | None,
                    recorded: Any = None, run: bool = False) -> tuple[int | None, str]:
    """The horizon H of the tests' range and where it came from (see the module docstring): ``horizon``, else the
    time limit the run recorded (``recorded``), else the log's truncated episodes, else none. ``run``: the log
    is a run directory's, whose missing record the source then mentions."""
    longest = int(lengths.max()) if lengths.size else 0
    for value, source in ((horizon, "given"), (recorded, RECORDED)):
        if value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
            raise ValueError(f"horizon must be a positive integer (the time limit in steps), got {value!r}"
                             + ("" if source == "given" else f" ({source})"))
        if longest > value:
            raise ValueError(f"horizon {value} is shorter than an episode of the log ({longest} steps)"
                             + ("" if source == "given" else f" ({source})"))
        return int(value), source
    missing = NO_RECORD if run else ""
    if "truncated" in steps and lengths.size:
        trunc = steps.groupby("episode", sort=False)["truncated"].max().to_numpy()
        if trunc.any():
            limit = int(lengths[trunc == 1].max())
            if limit >= longest:
                return limit, FROM_LOG + missing
    return None, "none known: G = 1/(1 - gamma), valid for any horizon (pass horizon= for more power)" + missing
