"""The algorithms selectable with ``--algo``: PVP, its ablations and the RL baselines are flags on
the one TD3 learner and the one DQN learner (paper §4, §5.4 and Table 3), never copies.

==============  =====================================================================
``pvp``         proxy-value loss + reward-free TD on both buffers, balanced sampling
``pvp-no-td``   J_TD = 0 (proxy-value loss only)
``pvp-reward``  the task reward inside the TD target
``pvp-no-bb``   one buffer, uniform sampling (no balanced buffers)
``pvp-no-nb``   the human buffer only (novice transitions discarded)
``pvp-cql``     the CQL objective of §4.2, ``I·(Q(s,a_n) − Q(s,a_h))``, instead of PV
``pvp-released``  PVP as the NeurIPS release (metadriverse/pvp) computes it: no label on the takeover
                start (``losses.takeover_label``); TD3: the proxy term's mean reduction over every row
                (``losses.released_proxy_value_loss``); DQN: its Huber TD loss without the ½
``td3``         TD3 with the task reward, no human, Gaussian exploration (continuous)
``dqn``         DQN with the task reward, no human, ε-greedy exploration (discrete)
``pvp-sp``      PVP on a SAC-style stochastic novice ("PVP w/ SP", §5.4; continuous)
``haco``        HACO as Li et al. (2022) and its code define it: SAC + CQL-style proxy term + twin
                intervention-cost critics learned on the novice action, cost 1 − cos(a_h, a_n)
                charged at takeover starts; one buffer, uniform sampling, stochastic novice
``haco-no-sp``  ``haco`` with a deterministic novice ("HACO w/o SP", §5.4; continuous)
``haco-pvp-repo``  the PVP repository's rewrite of HACO: unit cost on every takeover step, one cost
                critic learned on the behaviour action
``sac-lag``     SAC-Lagrangian: SAC with the task reward, a safety-cost critic and a learned
                Lagrange multiplier on it (cost limit ``learner.cost_limit``; no human)
``sac``, ``ppo``  Stable-Baselines3's SAC and PPO on the task reward, no human (the ``baselines`` extra;
                :mod:`pvp_hitl.run.external`)
``expert``      the task's expert alone ("Human Demo." of Table 1): it drives ``steps`` training steps,
                then is evaluated (:mod:`pvp_hitl.run.external`)
``bc``          behaviour cloning on expert demonstrations, trained offline (Table 1)
``hg-dagger``   human-gated DAgger (Kelly et al., 2019) with its round protocol: a BC warm start on
                demonstrations, then rounds of human-gated collection, each followed by retraining
                on the aggregate of the human-labelled data (``hg-dagger-online``: a gradient step per
                environment step instead)
``iwr``         intervention weighted regression (Mandlekar et al., 2020), the same rounds, all steps
                cloned with the human steps up-weighted (``iwr-online``: online)
==============  =====================================================================

The PVP variants run on TD3 for continuous tasks and on DQN for discrete ones; the SAC-based ones
(:mod:`pvp_hitl.learners.sac`) need a continuous task; the imitation baselines (:mod:`pvp_hitl.learners.imitation`)
run on both, with the MiniGrid CNN (categorical head) or the MLP (tanh regression).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

from pvp_hitl import _blas
from pvp_hitl.config import TD_LOSSES, LearnerConfig, RunConfig

BC_EPOCHS = 20  # default offline budget of bc: passes over the demonstrations
# the DQN baseline's ε-greedy schedules: (fraction of the run, initial ε, final ε)
EXPLORATION_SCHEDULES = {"standard": (0.1, 1.0, 0.05), "appendix": (0.3, 0.0, 0.05)}


@dataclass(frozen=True)
class Variant:
    """Flags that turn the base learner into one algorithm.

    Attributes:
        base: "td3", "dqn", "sac", "imitation" or None (TD3 or DQN, chosen by the task's action space).
        proxy: "pv" (PVP's proxy-value loss), "cql" (§4.2) or None.
        td: use the TD loss.
        reward: put the task reward into the TD target.
        balanced: two buffers with N/2 + N/2 sampling.
        novice_data: keep the novice (non-takeover) transitions.
        human: a human shares control.
        explore: exploration noise / ε-greedy (the RL baselines), sampling a ~ π(·|s) (the SAC
            novices); PVP's novice is deterministic.
        stochastic: SAC's stochastic policy with the entropy terms and a learned temperature;
            False = a deterministic actor (tanh of the mean) without entropy ("w/o SP").
        cost_critic: a cost critic Q^C; the actor maximises Q − Q^C (HACO) or Q − λ Q^C (SAC-Lag).
        cost_signal: what Q^C learns: "intervention" (HACO's intervention cost, ``haco_cost``) or
            "safety" (the task's safety cost, SAC-Lag).
        cost_action: the action Q^C is learned on: "novice" (HACO, Li et al.) or "behavior".
        cost_critics: 2 (twin cost critics, min over them as for Q) or 1.
        lagrangian: SAC-Lag's learned multiplier λ on Q^C against ``cost_limit``.
        weighted: IWR's weights, human steps up-weighted by the novice/human count ratio.
        offline: collect demonstrations first, train once on them afterwards (BC).
        rounds: HG-DAgger / IWR's round protocol (BC warm start, rounds of collection, retraining on
            the aggregate at each round end; no updates within a round).
        discrete: the task's action space, set by :func:`variant` (picks the imitation defaults).
        released: the NeurIPS release's PVP objective (``pvp-released``): the takeover-start step
            unlabelled; TD3 with the release's loss reduction, DQN with its Huber TD loss at scale 1.
    """

    base: str | None = None
    proxy: str | None = "pv"
    td: bool = True
    reward: bool = False
    balanced: bool = True
    novice_data: bool = True
    human: bool = True
    explore: bool = False
    stochastic: bool = False
    cost_critic: bool = False
    cost_signal: str = "intervention"
    cost_action: str = "novice"
    cost_critics: int = 2
    lagrangian: bool = False
    weighted: bool = False
    offline: bool = False
    rounds: bool = False
    discrete: bool | None = None
    released: bool = False


_PVP = Variant()
_HACO = Variant(base="sac", proxy="cql", balanced=False, explore=True, stochastic=True, cost_critic=True)
_IMITATION = Variant(base="imitation", proxy=None, td=False, balanced=False)
ALGOS: dict[str, Variant] = {
    "pvp": _PVP,
    "pvp-no-td": replace(_PVP, td=False),
    "pvp-reward": replace(_PVP, reward=True),
    "pvp-no-bb": replace(_PVP, balanced=False),
    "pvp-no-nb": replace(_PVP, novice_data=False),
    "pvp-cql": replace(_PVP, proxy="cql"),
    "pvp-released": replace(_PVP, released=True),
    "td3": Variant(base="td3", proxy=None, reward=True, balanced=False, human=False, explore=True),
    "dqn": Variant(base="dqn", proxy=None, reward=True, balanced=False, human=False, explore=True),
    "pvp-sp": replace(_PVP, base="sac", explore=True, stochastic=True),
    "haco": _HACO,
    "haco-no-sp": replace(_HACO, explore=False, stochastic=False),
    "haco-pvp-repo": replace(_HACO, cost_action="behavior", cost_critics=1),
    "sac-lag": Variant(base="sac", proxy=None, reward=True, balanced=False, human=False, explore=True,
                       stochastic=True, cost_critic=True, cost_signal="safety", cost_action="behavior",
                       cost_critics=1, lagrangian=True),
    "sac": Variant(base="sb3", proxy=None, td=False, reward=True, balanced=False, human=False, explore=True),
    "ppo": Variant(base="sb3", proxy=None, td=False, reward=True, balanced=False, human=False, explore=True),
    "expert": Variant(base="expert", proxy=None, td=False, balanced=False),
    "bc": replace(_IMITATION, offline=True),
    "hg-dagger": replace(_IMITATION, novice_data=False, rounds=True),
    "hg-dagger-online": replace(_IMITATION, novice_data=False),
    "iwr": replace(_IMITATION, weighted=True, rounds=True),
    "iwr-online": replace(_IMITATION, weighted=True),
}
SB3_CONTINUOUS_ONLY = ("sac",)


def variant(algo: str, discrete: bool) -> Variant:
    """The flags of ``algo`` on a task with a discrete (``True``) or continuous action space."""
    if algo not in ALGOS:
        raise ValueError(f"unknown algo {algo!r}; known algos: {', '.join(ALGOS)}")
    v = ALGOS[algo]
    base = v.base or ("dqn" if discrete else "td3")
    if base == "dqn" and not discrete:
        raise ValueError(f"algo {algo!r} is DQN-based and needs a discrete action space; use td3 or pvp")
    if base == "td3" and discrete:
        raise ValueError(f"algo {algo!r} is TD3-based and needs a continuous action space; use dqn or pvp")
    if algo in SB3_CONTINUOUS_ONLY and discrete:
        raise ValueError(f"algo {algo!r} needs a continuous action space; on a discrete task use ppo or dqn")
    if base == "sac" and discrete:
        raise ValueError(f"algo {algo!r} is SAC-based and needs a continuous action space (a continuous task "
                         f"such as highway); on a discrete task use pvp, bc, hg-dagger or iwr")
    return replace(v, base=base, discrete=discrete)


# ``learner.precision = "auto"``: the matrix products' precision, chosen per CPU and learner (issue 29).
#
# bf16 autocast pays where the CPU multiplies bf16 faster than fp32 and the products are large enough to
# outweigh the casts. Measured (``bench/perf/update_throughput.py --precision``, bench/README.md, "Precision"):
# on an AMD EPYC (Zen 4: AVX-512 bf16, no AMX) a PVP-TD3 update takes 0.63x its fp32 time on MetaDrive's
# 257-float observation and 0.82x on highway's 35, TD3 0.85x, HACO (SAC) 0.86x, while the MiniGrid CNN's
# DQN update takes 1.6x; on an Intel Xeon with AMX a single learner's bf16 update was slower than fp32
# (session 4: 202 against 230 TD3 updates/s). So "auto" is "bf16" for the MLP learners on a CPU with
# AVX-512 bf16 and no AMX, "fp32" elsewhere. The choice is made once, before a run starts, and written in
# its ``config.toml``: a resumed run keeps it on any machine.
MLP_BASES = ("td3", "sac")  # the learners whose networks are appendix F's 256x2 MLPs


@functools.cache
def cpu_flags() -> frozenset[str]:
    """This CPU's feature flags (:func:`pvp_hitl._blas.cpu_flags`: ``/proc/cpuinfo``; empty where it cannot be
    read), read once."""
    return frozenset(_blas.cpu_flags())


def resolve_precision(precision: str, base: str, device: str, flags: frozenset[str] | None = None) -> str:
    """``learner.precision`` as a run uses it: "auto" becomes "bf16" for an MLP learner (:data:`MLP_BASES`)
    on the CPU when ``flags`` (default: this CPU's) have ``avx512_bf16`` and not ``amx_bf16``, else
    "fp32"; "fp32" and "bf16" stay as they are."""
    if precision != "auto":
        return precision
    flags = cpu_flags() if flags is None else flags
    bf16_units = "avx512_bf16" in flags and "amx_bf16" not in flags
    return "bf16" if base in MLP_BASES and str(device) == "cpu" and bf16_units else "fp32"


def resolve_learner_config(cfg: LearnerConfig, v: Variant) -> LearnerConfig:
    """Fill the per-kind defaults of appendix F (the None fields of ``cfg``).

    SAC-based algos take HACO's column (lr 3e-4 for actor, critics and temperature, batch 128,
    learning starts 100); the paper gives no table for the imitation baselines, which take the
    column of the value learner of their action space (TD3 / DQN) with lr 1e-3.
    """
    if v.base == "sac":
        defaults = {"lr": 3e-4, "batch_size": 128, "learning_starts": 100, "gradient_steps": 1,
                    "stop_td_at_takeover_start": v.human and v.proxy == "pv",
                    "haco_cost": ("cosine-start" if v.cost_action == "novice" else "unit")
                    if v.cost_critic and v.cost_signal == "intervention" else None}
    else:
        td3 = v.base == "td3" or (v.base == "imitation" and v.discrete is False)
        defaults = {
            "lr": 1e-3 if v.base == "imitation" else 1e-4,
            "batch_size": 100 if td3 else 256,
            "learning_starts": (10_000 if v.explore else 100) if td3 else 50,
            "gradient_steps": 1 if td3 else 32,
            "stop_td_at_takeover_start": v.base == "td3" and v.human,
        }
    if cfg.exploration_schedule not in EXPLORATION_SCHEDULES:
        raise ValueError(f"learner.exploration_schedule must be one of {', '.join(EXPLORATION_SCHEDULES)}, "
                         f"got {cfg.exploration_schedule!r}")
    fraction, initial, final = EXPLORATION_SCHEDULES[cfg.exploration_schedule]
    defaults.update(exploration_fraction=fraction, exploration_initial_eps=initial, exploration_final_eps=final)
    if cfg.td_loss not in TD_LOSSES:
        raise ValueError(f"learner.td_loss must be one of {', '.join(TD_LOSSES)}, got {cfg.td_loss!r}")
    resolved = {k: val for k, val in defaults.items() if getattr(cfg, k) is None}
    return replace(cfg, **resolved, precision=resolve_precision(cfg.precision, v.base, cfg.device))


def resolve_run_config(cfg: RunConfig, v: Variant) -> RunConfig:
    """The run ``cfg`` as the trainer runs it, as a new config (``cfg`` is not changed).

    The learner's None fields take the defaults of :func:`resolve_learner_config`. ``bc`` becomes its
    offline run: N = ``learner.bc_demo_steps`` (default: ``steps``) demonstration steps (``steps`` =
    N); updates only after the last one (``learning_starts`` = N); an offline budget of
    ``gradient_steps`` = ⌈bc_epochs · N / batch_size⌉ updates (``bc_epochs`` default
    :data:`BC_EPOCHS`); only the final evaluation (``eval.every = 0``: the policy does not change while
    the demonstrations are collected). Idempotent: a resumed run resolves to the same config.
    """
    learner = resolve_learner_config(cfg.learner, v)
    if not v.offline:
        return replace(cfg, learner=learner)
    lc = cfg.learner
    n = cfg.steps if lc.bc_demo_steps is None else lc.bc_demo_steps
    epochs = BC_EPOCHS if lc.bc_epochs is None else lc.bc_epochs
    for name, value in (("bc_demo_steps", n), ("bc_epochs", epochs)):
        if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
            raise ValueError(f"learner.{name} must be a positive integer, got {value!r}")
    offline = replace(lc, bc_demo_steps=n, bc_epochs=epochs, learning_starts=n,
                      gradient_steps=math.ceil(epochs * n / learner.batch_size))
    return replace(cfg, steps=n, learner=resolve_learner_config(offline, v), eval=replace(cfg.eval, every=0))
