"""The algorithms selectable with ``--algo``: PVP, its ablations and the RL baselines are flags on
the one TD3 learner and the one DQN learner (paper §4, §5.4 and Table 3), never copies.

==============  =====================================================================
``pvp``         proxy-value loss + reward-free TD on both buffers, balanced sampling
``pvp-no-td``   J_TD = 0 (proxy-value loss only)
``pvp-reward``  the task reward inside the TD target
``pvp-no-bb``   one buffer, uniform sampling (no balanced buffers)
``pvp-no-nb``   the human buffer only (novice transitions discarded)
``pvp-cql``     the CQL objective of §4.2, ``I·(Q(s,a_n) − Q(s,a_h))``, instead of PV
``td3``         TD3 with the task reward, no human, Gaussian exploration (continuous)
``dqn``         DQN with the task reward, no human, ε-greedy exploration (discrete)
==============  =====================================================================

The PVP variants run on TD3 for continuous tasks and on DQN for discrete ones.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from pvp_hitl.config import LearnerConfig


@dataclass(frozen=True)
class Variant:
    """Flags that turn the base learner into one algorithm.

    Attributes:
        base: "td3", "dqn" or None (chosen by the task's action space).
        proxy: "pv" (PVP's proxy-value loss), "cql" (§4.2) or None.
        td: use the TD loss.
        reward: put the task reward into the TD target.
        balanced: two buffers with N/2 + N/2 sampling.
        novice_data: keep the novice (non-takeover) transitions.
        human: a human shares control.
        explore: exploration noise / ε-greedy (the RL baselines); PVP's novice is deterministic.
    """

    base: str | None = None
    proxy: str | None = "pv"
    td: bool = True
    reward: bool = False
    balanced: bool = True
    novice_data: bool = True
    human: bool = True
    explore: bool = False


_PVP = Variant()
ALGOS: dict[str, Variant] = {
    "pvp": _PVP,
    "pvp-no-td": replace(_PVP, td=False),
    "pvp-reward": replace(_PVP, reward=True),
    "pvp-no-bb": replace(_PVP, balanced=False),
    "pvp-no-nb": replace(_PVP, novice_data=False),
    "pvp-cql": replace(_PVP, proxy="cql"),
    "td3": Variant(base="td3", proxy=None, reward=True, balanced=False, human=False, explore=True),
    "dqn": Variant(base="dqn", proxy=None, reward=True, balanced=False, human=False, explore=True),
}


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
    return replace(v, base=base)


def resolve_learner_config(cfg: LearnerConfig, v: Variant) -> LearnerConfig:
    """Fill the per-kind defaults of appendix F (the None fields of ``cfg``)."""
    td3 = v.base == "td3"
    defaults = {
        "batch_size": 100 if td3 else 256,
        "learning_starts": (10_000 if v.explore else 100) if td3 else 50,
        "gradient_steps": 1 if td3 else 32,
        "stop_td_at_takeover_start": td3 and v.human,
    }
    return replace(cfg, **{k: val for k, val in defaults.items() if getattr(cfg, k) is None})
