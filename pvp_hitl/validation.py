"""One validation of a whole run configuration, before anything is written (docs/design.md, "Runs").

:func:`validate_config` checks every value's type (from the dataclass annotations) and meaning: its
range (:data:`_RANGES`), the task (a registered one) and its options, the algorithm and the task ×
algorithm compatibility, the human's parameters against the task's time limit, the sizes of the
networks and the batch against what the run has, and that the device exists. It raises a ValueError
naming the key and the bad value. ``pvp-hitl train`` (also ``--resume``), the trainer, ``pvp-hitl
sweep`` (every combination, also with ``--dry-run``) use it. Checking a non-CPU device imports torch;
nothing else here does.
"""

from __future__ import annotations

import importlib.util
from typing import Any

from human_models.params import HumanParams
from pvp_hitl.config import (
    ADAMS,
    HACO_COSTS,
    MONITOR_BOUND,
    PRECISIONS,
    TD_LOSSES,
    EvalConfig,
    HumanConfig,
    LearnerConfig,
    RunConfig,
    RunOptions,
    check_types,
)
from pvp_hitl.learners.variants import ALGOS, EXPLORATION_SCHEDULES, Variant, resolve_learner_config, variant
from pvp_hitl.tasks import Task, task_class

HUMAN_KINDS = ("simulated", "keyboard", "gamepad")
MAX_SEED = 2**63 - 1
MAX_NOISE = 2.0  # actions lie in [-1, 1]: a noise (or clip) wider than the range only saturates them
MAX_HIDDEN_WIDTH = 16_384  # units of one hidden layer
MAX_HIDDEN_WEIGHTS = 2**25  # weights between the hidden layers of one network (the paper's 256×256: 65,536)
_COPIES = 12  # fp32 copies of a network a learner holds at most (TD3: actor, 2 critics, targets, Adam's moments)


def _choice(values: Any) -> tuple[Any, str]:
    return (lambda v: v in values), "one of " + ", ".join(repr(x) for x in values)


def _device_name(v: str) -> bool:
    return v == "cpu" or v == "cuda" or (v.startswith("cuda:") and v[5:].isdigit())


# (key, test, requirement) for the values that have a range; None values mean "the default" and pass
_RANGES: list[tuple[str, Any, str]] = [
    ("steps", lambda v: v >= 1, ">= 1"),
    ("seed", lambda v: 0 <= v <= MAX_SEED, f"in [0, {MAX_SEED}]"),
    ("learner.gamma", lambda v: 0 < v < 1, "in (0, 1)"),
    ("learner.tau", lambda v: 0 < v <= 1, "in (0, 1]"),
    ("learner.lr", lambda v: 0 < v <= 1, "in (0, 1]"),
    ("learner.batch_size", lambda v: v >= 1, ">= 1"),
    ("learner.learning_starts", lambda v: v >= 0, ">= 0"),
    ("learner.gradient_steps", lambda v: v >= 1, ">= 1"),
    ("learner.buffer_size", lambda v: v >= 1, ">= 1"),
    ("learner.q_value_bound", lambda v: v > 0, "> 0"),
    ("learner.pv_coefficient", lambda v: v >= 0, ">= 0"),
    ("learner.policy_delay", lambda v: v >= 1, ">= 1"),
    ("learner.target_policy_noise", lambda v: 0 <= v <= MAX_NOISE, f"in [0, {MAX_NOISE:g}] (actions lie in [-1, 1])"),
    ("learner.target_noise_clip", lambda v: 0 <= v <= MAX_NOISE, f"in [0, {MAX_NOISE:g}] (actions lie in [-1, 1])"),
    ("learner.exploration_noise", lambda v: 0 <= v <= MAX_NOISE, f"in [0, {MAX_NOISE:g}] (actions lie in [-1, 1])"),
    ("learner.exploration_schedule", *_choice(tuple(EXPLORATION_SCHEDULES))),
    ("learner.exploration_fraction", lambda v: 0 <= v <= 1, "in [0, 1]"),
    ("learner.exploration_initial_eps", lambda v: 0 <= v <= 1, "in [0, 1]"),
    ("learner.exploration_final_eps", lambda v: 0 <= v <= 1, "in [0, 1]"),
    ("learner.hidden", lambda v: len(v) >= 1 and all(1 <= h <= MAX_HIDDEN_WIDTH for h in v),
     f"a non-empty list of layer sizes in [1, {MAX_HIDDEN_WIDTH}]"),
    ("learner.bc_demo_steps", lambda v: v >= 1, ">= 1"),
    ("learner.bc_epochs", lambda v: v >= 1, ">= 1"),
    ("learner.haco_cost", *_choice(HACO_COSTS)),
    ("learner.td_loss", *_choice(TD_LOSSES)),
    ("learner.max_grad_norm", lambda v: v > 0, "> 0 (leave it out for no clipping)"),
    ("learner.cost_limit", lambda v: v >= 0, ">= 0 (an expected discounted sum of costs >= 0)"),
    ("learner.lagrange_lr", lambda v: 0 < v <= 1, "in (0, 1]"),
    ("learner.rounds", lambda v: v >= 1, ">= 1"),
    ("learner.round_steps", lambda v: v >= 1, ">= 1"),
    ("learner.warmup_steps", lambda v: v >= 1, ">= 1"),
    ("learner.round_epochs", lambda v: v >= 1, ">= 1"),
    ("learner.precision", *_choice(PRECISIONS)),
    ("learner.adam", *_choice(ADAMS)),
    ("learner.device", _device_name, "'cpu', 'cuda' or 'cuda:N'"),
    ("eval.every", lambda v: v >= 0, ">= 0 (0: only at the end)"),
    ("eval.episodes", lambda v: v >= 1, ">= 1"),
    ("eval.workers", lambda v: 0 <= v <= 64, "between 0 (in the training process) and 64"),
    ("run.checkpoint_every", lambda v: v >= 1, ">= 1"),
    ("run.person_checkpoint_every", lambda v: v >= 1, ">= 1 (leave it out: every episode end)"),
    ("human.rate", lambda v: 0.5 <= v <= 100, "in [0.5, 100] steps per second"),
    ("run.log_every", lambda v: v >= 1, ">= 1"),
    ("run.monitor_bound", *_choice(MONITOR_BOUND)),
]


def _get(cfg: RunConfig, key: str) -> Any:
    obj: Any = cfg
    for part in key.split("."):
        obj = getattr(obj, part)
    return obj


def check_values(cfg: Any) -> RunConfig:
    """The checks of each value alone: types, ranges, the human's kind and parameters, the network's
    size; returns ``cfg``."""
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
    hidden = cfg.learner.hidden
    weights = sum(a * b for a, b in zip(hidden, hidden[1:], strict=False))
    if weights > MAX_HIDDEN_WEIGHTS:
        gib = weights * 4 * _COPIES / 2**30
        raise ValueError(f"config key learner.hidden {hidden} has {weights:,} weights between its hidden layers "
                         f"(at most {MAX_HIDDEN_WEIGHTS:,}: about {gib:.1f} GiB for a learner's networks, targets "
                         "and optimiser state); use smaller layers")
    if cfg.human.kind not in HUMAN_KINDS:
        raise ValueError(f"config key human.kind must be one of {', '.join(HUMAN_KINDS)}, got {cfg.human.kind!r}")
    HumanParams.check(cfg.human, "config key human.")
    return cfg


def _uses_hidden(v: Variant) -> bool:
    """Whether the algorithm's networks are MLPs of ``learner.hidden`` (TD3, SAC, a continuous imitation
    policy); DQN and a discrete imitation policy are the MiniGrid CNN, SB3's and the expert have none of ours."""
    return v.base in ("td3", "sac") or (v.base == "imitation" and not v.discrete)


def check_time_limit(cfg: RunConfig, limit: int | None, task_id: str) -> None:
    """The human's delay against the task's time limit ``limit`` (None: unknown, nothing to check)."""
    if limit is not None and ALGOS[cfg.algo].human and cfg.human.kind == "simulated" and cfg.human.delay >= limit:
        raise ValueError(f"config key human.delay must be < {limit} (the time limit of task {task_id!r}, in "
                         f"steps), got {cfg.human.delay!r}: a takeover could never begin within an episode")


def _check_sizes(cfg: RunConfig, v: Variant) -> None:
    """The batch and the learning start against what the run collects. Only values other than the
    algorithm's default are checked (a run's ``config.toml`` holds the defaults too): a short test run
    keeps appendix F's batch and learning start, as before."""
    lc = cfg.learner
    default = resolve_learner_config(LearnerConfig(), v)
    steps = (lc.bc_demo_steps or cfg.steps) if v.offline else cfg.steps
    batch = default.batch_size if lc.batch_size is None else lc.batch_size
    chosen = batch != default.batch_size  # a default batch is held only to a buffer_size the user chose
    capacity = min(lc.buffer_size, steps) if chosen else lc.buffer_size
    if batch > capacity:
        why = "" if chosen else f", the default of algo {cfg.algo!r}"
        raise ValueError(f"config key learner.batch_size must be <= {capacity} (the replay capacity: learner."
                         f"buffer_size {lc.buffer_size}, {steps} steps collected), got {batch!r}{why}: no batch "
                         "could ever be drawn")
    if lc.learning_starts not in (None, default.learning_starts) and not (v.offline or v.rounds) and \
            lc.learning_starts > cfg.steps:
        raise ValueError(f"config key learner.learning_starts must be <= steps ({cfg.steps}), got "
                         f"{lc.learning_starts!r}: the run would end before its first update")
    for key in ("warmup_steps", "round_steps"):
        value = getattr(lc, key)
        if v.rounds and value is not None and value >= cfg.steps:
            raise ValueError(f"config key learner.{key} must be < steps ({cfg.steps}), got {value!r}: the run would "
                             "end before its first human-gated round")


def _check_monitor(cfg: RunConfig, v: Variant) -> None:
    """``run.monitor_bound`` needs a simulated human whose κ and ε are the parameters its draws use."""
    if cfg.run.monitor_bound == "off":
        return
    why = ("no human shares control" if not v.human or v.base in ("sb3", "expert") else
           "the demonstrator takes over at every step" if v.offline else
           f"a {cfg.human.kind} person's kappa and epsilon are unknown" if cfg.human.kind != "simulated" else
           f"human.action_noise {cfg.human.action_noise!r} samples the actions: epsilon is no parameter"
           if cfg.human.action_noise != "none" else None)
    if why:
        raise ValueError(f"config key run.monitor_bound must be 'off' for algo {cfg.algo!r} with this human, got "
                         f"{cfg.run.monitor_bound!r}: {why}, so there is no bound to monitor")


def _check_task(cfg: RunConfig, cls: type[Task], v: Variant) -> None:
    """The task's options, time limit, seeds and networks."""
    try:
        limit = cls.check_options(cfg.task_options or {})
    except ValueError as err:
        raise ValueError(f"config key task_options: {err}") from None
    check_time_limit(cfg, limit, cfg.task)
    seeds = min(len(cls.test_seeds), len(cls.val_seeds))
    if cfg.eval.episodes > seeds:
        raise ValueError(f"config key eval.episodes must be <= {seeds} (the test and validation seeds of task "
                         f"{cfg.task!r}; more episodes replay the same seeds), got {cfg.eval.episodes!r}")
    hidden = cfg.learner.hidden
    if not _uses_hidden(v) and hidden != LearnerConfig().hidden:
        nets = {"dqn": "the MiniGrid CNN", "imitation": "the MiniGrid CNN", "sb3": "Stable-Baselines3's own networks",
                "expert": "no network"}[v.base]
        raise ValueError(f"config key learner.hidden: algo {cfg.algo!r} on task {cfg.task!r} uses {nets}, which "
                         f"learner.hidden does not size; got {hidden!r}: leave learner.hidden out")


def check_device(device: str) -> None:
    """A non-CPU ``device`` must exist: this imports torch (only then) and asks it."""
    if device == "cpu":
        return
    if importlib.util.find_spec("torch") is None:
        raise ValueError(f"config key learner.device is {device!r}, but torch is not installed")
    import torch  # lazily: config validation stays torch-free on the CPU

    if not torch.cuda.is_available():
        raise ValueError(f"config key learner.device is {device!r}, but this torch ({torch.__version__}) sees no "
                         "CUDA device (torch.cuda.is_available() is False); use 'cpu'")
    index, count = int(device.partition(":")[2] or 0), torch.cuda.device_count()
    if index >= count:
        raise ValueError(f"config key learner.device is {device!r}, but torch sees {count} CUDA device(s) "
                         f"(cuda:0 to cuda:{count - 1})")


def validate_config(cfg: Any) -> RunConfig:
    """Check ``cfg`` (see the module docstring); returns it unchanged. Errors name the key and the value."""
    check_values(cfg)
    try:
        cls = task_class(cfg.task)
    except ValueError as err:
        raise ValueError(f"config key task: {err}") from None
    discrete = cls.discrete
    try:
        v = variant(cfg.algo, cls.discrete)
    except ValueError as err:
        raise ValueError(f"config key algo: {err}") from None
    if v.human and cfg.human.kind == "simulated":
        params = cfg.human.params().check_combinations("config key human.")
        params.check_task(cfg.task, discrete, getattr(cls, "throttle_axis", None), "config key human.")
    _check_task(cfg, cls, v)
    _check_sizes(cfg, v)
    _check_monitor(cfg, v)
    check_device(cfg.learner.device)
    return cfg


__all__ = ["HUMAN_KINDS", "check_device", "check_time_limit", "check_values", "validate_config"]
