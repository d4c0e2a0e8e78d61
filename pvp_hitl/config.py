"""Run configuration: dataclasses with the paper's defaults (appendix F), TOML in and out.

A run's ``config.toml`` is the fully resolved :class:`RunConfig`: top-level ``task, algo, steps,
seed`` and the tables ``[human]``, ``[learner]``, ``[eval]``, ``[run]``. Learner fields left as
None are resolved per task kind: the continuous (TD3) column or the discrete (DQN, MiniGrid)
column of appendix F.
"""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomli_w

from human_models.params import PARAM_NAMES, HumanParams
from pvp_hitl.config_tables import build, check_types, drop_none, set_key

__all__ = ["ADAMS", "HACO_COSTS", "MONITOR_BOUND", "PRECISIONS", "SAVED_RUN_DEFAULTS", "TABLES", "TD_LOSSES",
           "EvalConfig", "HumanConfig", "LearnerConfig", "RunConfig", "RunOptions", "check_types", "set_key"]

TD_LOSSES = ("mse", "huber")  # learner.td_loss: the squared TD error or the Huber loss
HACO_COSTS = ("cosine-start", "unit", "cosine")  # learner.haco_cost: HACO's intervention costs


@dataclass
class HumanConfig(HumanParams):
    """The human in the loop: its kind and, for a simulated one, its :class:`~human_models.HumanParams`.

    Attributes:
        kind: "simulated", "keyboard" or "gamepad" (the RL baselines ignore the human).
        rate: a person's device on a continuous task: steps per second it paces the run to (None: the
            devices' default, 5; highway's simulator then runs at half its real time).
        delay, epsilon, kappa, ...: the simulated human's parameters, every field of
            :class:`~human_models.HumanParams` (declared there once: flags, sweep ids and checks).
    """

    kind: str = "simulated"
    rate: float | None = None

    def params(self) -> HumanParams:
        """The simulated human's parameters alone."""
        return HumanParams(**{name: getattr(self, name) for name in PARAM_NAMES})


@dataclass
class LearnerConfig:
    """Hyper-parameters (appendix F). None = the default for the task kind, shown as TD3 / DQN.

    Attributes:
        gamma: discount γ = 0.99.
        tau: target-network polyak rate τ = 0.005.
        lr: learning rate 1e-4; 3e-4 for actor, critics and temperature of the SAC-based algos (HACO's
            table); 1e-3 for the imitation baselines (no table in the paper).
        batch_size: 100 / 256.
        learning_starts: steps before learning: PVP 100 / 50; TD3 baseline 10,000; DQN baseline 50.
        gradient_steps: gradient steps per environment step: 1 / 32.
        buffer_size: replay capacity (per buffer).
        q_value_bound: B of the proxy-value loss = 1.
        pv_coefficient: weight of the proxy-value (or CQL) term = 1.
        stop_td_at_takeover_start: mask the TD loss on takeover-start steps: True / False.
        policy_delay, target_policy_noise, target_noise_clip: TD3's 2, 0.2, 0.5.
        exploration_noise: Gaussian action noise of the TD3 baseline = 0.1.
        exploration_schedule: the DQN baseline's ε-greedy schedule, filling the three fields below
            when they are None: "appendix" (the default: appendix F's DQN (MiniGrid) table read
            literally, ε from 0 to 0.05 over the first 30 % of the run; the stronger of the two on
            minigrid-tworoom, 3 seeds: bench/README.md) or "standard" (SB3's DQN defaults: 1.0 to 0.05
            over the first 10 %).
        exploration_fraction, exploration_initial_eps, exploration_final_eps: the schedule's fraction
            of the run, initial and final ε (None = from ``exploration_schedule``).
        hidden: MLP hidden sizes (256, 256) of TD3, SAC and the continuous imitation policy; the MiniGrid
            CNN, SB3's networks and the expert have none, and refuse another value.
        bc_demo_steps: ``bc`` only: the number of expert demonstration steps (the paper uses 30K);
            None = the run's ``steps``, which is then set to it.
        bc_epochs: ``bc`` only: passes over the demonstrations of the offline training (None = 20);
            ``bc`` resolves ``gradient_steps`` to ⌈bc_epochs · N / batch_size⌉, all taken after the
            last demonstration, and ``learning_starts`` to N.
        haco_cost: HACO's intervention cost: "cosine-start" (1 − cos(a_h, a_n) at takeover starts
            only: Li et al. 2022, the default of ``haco``), "unit" (1 at every takeover step: the
            PVP repository's rewrite, the default of ``haco-pvp-repo``) or "cosine" (1 − cos at every
            takeover step).
        td_loss: ρ of the TD loss: "mse" (the paper's squared error, eq:td-learning; default) or
            "huber" (δ = 1, SB3's DQN).
        max_grad_norm: clip the gradient's global norm to this (> 0) before each optimiser step (SB3's DQN
            uses 10); None = no clipping (the default: appendix F names none).
        cost_limit: SAC-Lag's limit d on the expected discounted episode cost, 0 by default: the
            multiplier λ ≥ 0 grows while Q^C(s, π(s)) > d (``sac-lag`` only).
        lagrange_lr: SAC-Lag's learning rate of log λ (None = ``lr``).
        rounds: HG-DAgger / IWR round protocol (:mod:`pvp_hitl.learners.rounds`): rounds of
            human-gated collection after the BC warm start (the paper's 5).
        round_steps: environment steps per round (the paper's 5,000); None = ``steps`` / (rounds + 1),
            so 30,000 steps give the paper's 5 × 5,000 after a warm start of 5,000.
        warmup_steps: demonstration steps of the BC warm start before the first round (None = one
            round's steps).
        round_epochs: passes over the aggregate data set at the end of the warm start and of each
            round (None = 20, bc's offline budget).
        precision: "auto" (default), "fp32" or "bf16" (the updates' matrix products under bf16 autocast;
            parameters, optimiser and losses in fp32). "auto" resolves, before the run starts and its
            ``config.toml`` is written, to "bf16" for the MLP learners (TD3, SAC and their variants) on a
            CPU with AVX-512 bf16 instructions and no AMX (an AMD EPYC Zen 4: a PVP-TD3 update 0.63x the
            fp32 time on MetaDrive's observation, 0.82x on highway's), and to "fp32" otherwise: the
            MiniGrid CNN (bf16 1.6x slower there), Intel CPUs with AMX (a single learner's bf16 update
            measured slower, bench/README.md), CPUs without bf16 units, CUDA (untested). See
            :func:`pvp_hitl.learners.variants.resolve_precision`.
        adam: the optimiser's kernel: "fused" (default; torch's fused Adam, one pass per parameter
            tensor) or "flat" (our seven-pass Adam on the flat parameter tensor, the default before issue
            29, ~3x the CPU time); the same Adam, rounded differently in the last bit.
        device: "cpu" (default) or "cuda" / "cuda:N": where the networks, optimiser and batches live.
    """

    gamma: float = 0.99
    tau: float = 0.005
    lr: float | None = None
    batch_size: int | None = None
    learning_starts: int | None = None
    gradient_steps: int | None = None
    buffer_size: int = 1_000_000
    q_value_bound: float = 1.0
    pv_coefficient: float = 1.0
    stop_td_at_takeover_start: bool | None = None
    policy_delay: int = 2
    target_policy_noise: float = 0.2
    target_noise_clip: float = 0.5
    exploration_noise: float = 0.1
    exploration_schedule: str = "appendix"
    exploration_fraction: float | None = None
    exploration_initial_eps: float | None = None
    exploration_final_eps: float | None = None
    hidden: list[int] = field(default_factory=lambda: [256, 256])
    bc_demo_steps: int | None = None
    bc_epochs: int | None = None
    haco_cost: str | None = None
    td_loss: str = "mse"
    max_grad_norm: float | None = None
    cost_limit: float = 0.0
    lagrange_lr: float | None = None
    rounds: int = 5
    round_steps: int | None = None
    warmup_steps: int | None = None
    round_epochs: int | None = None
    precision: str = "auto"
    device: str = "cpu"
    adam: str = "fused"


PRECISIONS = ("auto", "fp32", "bf16")  # learner.precision
ADAMS = ("fused", "flat")  # learner.adam
# A run's own config.toml written before a field's default changed holds no such key; reading it back
# (resume, checks against the checkpoint) takes the value it ran with, not the new default.
SAVED_RUN_DEFAULTS: dict[str, dict[str, Any]] = {"learner": {"adam": "flat", "precision": "fp32"}}


@dataclass
class EvalConfig:
    """Evaluation of the novice alone (no human) on the task's test seeds.

    Attributes:
        every: evaluate every this many training steps (0 = only at the end).
        episodes: episodes per split and evaluation (the first seeds of the validation and of the test split).
        workers: evaluate in this many worker processes while training goes on (0 = in the training
            process, pausing it). The rows are the same either way (:mod:`pvp_hitl.run.eval_pool`); a run
            waits for its evaluations before each checkpoint and at the end.
    """

    every: int = 2000
    episodes: int = 20
    workers: int = 0


@dataclass
class RunOptions:
    """Attributes:
        checkpoint_every: write a checkpoint at the first episode end after this many steps.
        person_checkpoint_every: the same with a person at a device (human.kind keyboard or gamepad);
            None = at every episode end (a person's steps are slow and cannot be replayed).
        tensorboard: also write TensorBoard logs (loss terms, Q values, takeover rate, evaluations,
            hparams; needs the ``tensorboard`` extra; :mod:`pvp_hitl.run.logger`).
        wandb: also log to Weights & Biases, offline, under ``DIR/wandb`` (the ``wandb`` extra).
        log_every: the loss terms and the takeover rate are logged every this many steps.
        log_observations: also keep every observation (``observations.bin``, :mod:`runlog.obslog`),
            which ``pvp-hitl export`` needs.
        progress: show a progress bar.
        monitor_bound: watch the bound as training goes (docs/design.md, "The bound"): "off" (the default),
            "log" (each finished episode goes to :class:`analysis.monitor.BoundMonitor` with the run's γ, κ, ε
            and the task's time limit; its verdicts go to ``bound_monitor.csv``) or "stop" (also stop the run,
            with a checkpoint and its summary, when the tight verdict becomes "violated").
    """

    checkpoint_every: int = 5000
    person_checkpoint_every: int | None = None
    tensorboard: bool = False
    wandb: bool = False
    log_every: int = 100
    log_observations: bool = False
    progress: bool = True
    monitor_bound: str = "off"


    def checkpoint_interval(self, person: bool) -> int:
        """Steps between checkpoints (each at an episode end): a person's run's, or any other's."""
        return (self.person_checkpoint_every or 1) if person else self.checkpoint_every


MONITOR_BOUND = ("off", "log", "stop")  # run.monitor_bound


@dataclass
class RunConfig:
    """One training run. ``algo`` is one of :data:`pvp_hitl.learners.variants.ALGOS`; ``task_options``
    (the ``[task_options]`` table, e.g. highway's ``destination`` or ``vehicles_count``) are keyword
    arguments of the task's constructor, for training and evaluation alike (None: the task's defaults)."""

    task: str = "minigrid-tworoom"
    task_options: dict[str, Any] | None = None
    algo: str = "pvp"
    steps: int = 10_000
    seed: int = 0
    human: HumanConfig = field(default_factory=HumanConfig)
    learner: LearnerConfig = field(default_factory=LearnerConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)
    run: RunOptions = field(default_factory=RunOptions)

    def to_dict(self) -> dict[str, Any]:
        return drop_none(dataclasses.asdict(self))

    def save(self, path: str | Path) -> None:
        Path(path).write_text(tomli_w.dumps(self.to_dict()))

    @classmethod
    def from_dict(cls, data: dict[str, Any], *, saved: bool = False) -> RunConfig:
        """A config from its TOML tables; ``saved``: ``data`` is a run's own saved config (its
        ``config.toml`` or checkpoint), whose missing keys of :data:`SAVED_RUN_DEFAULTS` take their old values."""
        if saved:
            data = {**data, **{table: {**old, **data.get(table, {})} for table, old in SAVED_RUN_DEFAULTS.items()}}
        return build(cls, data, "", TABLES)

    @classmethod
    def load(cls, path: str | Path, *, saved: bool = False) -> RunConfig:
        path = Path(path)
        try:
            data = tomllib.loads(path.read_text())
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as err:  # each names the file
            raise ValueError(f"cannot read config {path}: {err}") from err
        try:
            return cls.from_dict(data, saved=saved)
        except ValueError as err:
            raise ValueError(f"config {path}: {err}") from None


# the tables of a RunConfig by name: how from_dict reads them, and for readers of its keys (sweeps.spec)
TABLES: dict[str, type] = {"human": HumanConfig, "learner": LearnerConfig, "eval": EvalConfig, "run": RunOptions}
