"""One validation of a whole run configuration, before anything is written (docs/design.md, "Runs").

:func:`validate_config` checks every value's type (from the dataclass annotations) and range, the
task and the algorithm, the task × algorithm compatibility and the human's parameters, and raises a
ValueError naming the key and the bad value. ``pvp-hitl train``, the trainer, ``pvp-hitl sweep``
(every combination, also with ``--dry-run``) use it.
"""

from __future__ import annotations

from typing import Any

from human_models.params import HumanParams
from pvp_hitl.config import PRECISIONS, EvalConfig, HumanConfig, LearnerConfig, RunConfig, RunOptions, check_types
from pvp_hitl.learners.variants import variant
from pvp_hitl.tasks import task_class

HUMAN_KINDS = ("simulated", "keyboard", "gamepad")
MAX_SEED = 2**63 - 1


# (key, test, requirement) for the values that have a range; None values mean "the default" and pass
_RANGES: list[tuple[str, Any, str]] = [
    ("steps", lambda v: v >= 1, ">= 1"),
    ("seed", lambda v: 0 <= v <= MAX_SEED, f"in [0, {MAX_SEED}]"),
    ("learner.gamma", lambda v: 0 < v < 1, "in (0, 1)"),
    ("learner.tau", lambda v: 0 < v <= 1, "in (0, 1]"),
    ("learner.lr", lambda v: v > 0, "> 0"),
    ("learner.batch_size", lambda v: v >= 1, ">= 1"),
    ("learner.learning_starts", lambda v: v >= 0, ">= 0"),
    ("learner.gradient_steps", lambda v: v >= 1, ">= 1"),
    ("learner.buffer_size", lambda v: v >= 1, ">= 1"),
    ("learner.q_value_bound", lambda v: v > 0, "> 0"),
    ("learner.pv_coefficient", lambda v: v >= 0, ">= 0"),
    ("learner.policy_delay", lambda v: v >= 1, ">= 1"),
    ("learner.target_policy_noise", lambda v: v >= 0, ">= 0"),
    ("learner.target_noise_clip", lambda v: v >= 0, ">= 0"),
    ("learner.exploration_noise", lambda v: v >= 0, ">= 0"),
    ("learner.exploration_fraction", lambda v: 0 <= v <= 1, "in [0, 1]"),
    ("learner.exploration_initial_eps", lambda v: 0 <= v <= 1, "in [0, 1]"),
    ("learner.exploration_final_eps", lambda v: 0 <= v <= 1, "in [0, 1]"),
    ("learner.hidden", lambda v: all(h >= 1 for h in v), "a list of positive layer sizes"),
    ("learner.bc_demo_steps", lambda v: v >= 1, ">= 1"),
    ("learner.bc_epochs", lambda v: v >= 1, ">= 1"),
    ("learner.haco_cost", lambda v: v in ("unit", "cosine"), "'unit' or 'cosine'"),
    ("learner.precision", lambda v: v in PRECISIONS, " or ".join(repr(p) for p in PRECISIONS)),
    ("learner.device", lambda v: v == "cpu" or v == "cuda" or (v.startswith("cuda:") and v[5:].isdigit()),
     "'cpu', 'cuda' or 'cuda:N'"),
    ("eval.every", lambda v: v >= 0, ">= 0 (0: only at the end)"),
    ("eval.episodes", lambda v: v >= 1, ">= 1"),
    ("eval.workers", lambda v: 0 <= v <= 64, "between 0 (in the training process) and 64"),
    ("run.checkpoint_every", lambda v: v >= 1, ">= 1"),
    ("run.log_every", lambda v: v >= 1, ">= 1"),
]


def _get(cfg: RunConfig, key: str) -> Any:
    obj: Any = cfg
    for part in key.split("."):
        obj = getattr(obj, part)
    return obj


def check_values(cfg: Any) -> RunConfig:
    """The checks of each value alone: types, ranges, the human's kind and parameters; returns ``cfg``."""
    if not isinstance(cfg, RunConfig):
        raise ValueError(f"a run configuration must be a RunConfig, got {cfg!r}")
    for name, cls in (("human", HumanConfig), ("learner", LearnerConfig), ("eval", EvalConfig), ("run", RunOptions)):
        if not isinstance(getattr(cfg, name), cls):
            raise ValueError(f"config key {name} must be a table, got {getattr(cfg, name)!r}")
    check_types(cfg, "")
    for key, ok, requirement in _RANGES:
        value = _get(cfg, key)
        if value is not None and not ok(value):
            raise ValueError(f"config key {key} must be {requirement}, got {value!r}")
    if cfg.human.kind not in HUMAN_KINDS:
        raise ValueError(f"config key human.kind must be one of {', '.join(HUMAN_KINDS)}, got {cfg.human.kind!r}")
    HumanParams.check(cfg.human, "config key human.")
    return cfg


def validate_config(cfg: Any) -> RunConfig:
    """Check ``cfg`` (see the module docstring); returns it unchanged. Errors name the key and the value."""
    check_values(cfg)
    try:
        cls = task_class(cfg.task)
    except ValueError as err:
        raise ValueError(f"config key task: {err}") from None
    discrete = cls.discrete
    try:
        v = variant(cfg.algo, discrete)
    except ValueError as err:
        raise ValueError(f"config key algo: {err}") from None
    if v.human and cfg.human.kind == "simulated":
        params = cfg.human.params().check_combinations("config key human.")
        params.check_task(cfg.task, discrete, getattr(cls, "throttle_axis", None), "config key human.")
    return cfg


__all__ = ["HUMAN_KINDS", "check_values", "validate_config"]
