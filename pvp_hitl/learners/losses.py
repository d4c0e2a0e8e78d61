"""Every loss of the paper, written once (docs/design.md, "The learners").

The value-based learners call these with their Q-values: DQN with one critic (shape ``(B,)``), TD3
and SAC with an ensemble (shape ``(n, B)``: each critic gets the loss, the results are summed over
critics). ``n_batch`` is the batch size N; a term that is non-zero only on some rows (the proxy
terms live on the intervened rows) may be given just those rows and still be averaged over N.

Per critic Q and batch of N transitions (the tex labels are those of the paper's source)::

    J_TD  = c · (1/N) Σ_i m_i (Q(s_i, a_i) − y_i)²                          eq:td-learning
    y     = r + γ (1 − done) V̂(s')            (r = 0: reward-free PVP)
    J_PV  = (1/N) Σ_i I_i [(Q(s_i, a_h,i) − B)² + (Q(s_i, a_n,i) + B)²]     equation:proxy-q-labeling
    J_CQL = (1/N) Σ_i I_i [Q(s_i, a_n,i) − Q(s_i, a_h,i)]                   §4.2, "Connection to CQL"
    J     = J_PV + J_TD                                                     eq:pvp-main-loss

with m the TD mask (0 at takeover starts when ``stop_td_at_takeover_start``) and c the TD scale
(½ for TD3 and SAC, as their original implementations). HACO's intervention cost (Li et al., 2022)
and behaviour cloning's weighted regression are here too.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F


def td_target(next_value: torch.Tensor, done: torch.Tensor, gamma: float,
              reward: torch.Tensor | None = None) -> torch.Tensor:
    """``y = r + γ (1 − done) V̂(s')``; without ``reward`` the reward-free target of eq:td-learning."""
    target = gamma * (1 - done) * next_value
    return target if reward is None else reward + target


def td_loss(q: torch.Tensor, target: torch.Tensor, mask: torch.Tensor | None = None,
            scale: float = 1.0) -> torch.Tensor:
    """``J_TD = scale · mean_i m_i (Q_i − y_i)²`` per critic, summed over the critics (eq:td-learning)."""
    error = q - target
    if mask is not None:
        error = mask * error
    loss = error.pow(2).mean(dim=-1).sum()
    return loss if scale == 1.0 else scale * loss


def proxy_value_loss(q_human: torch.Tensor, q_novice: torch.Tensor, intervene: torch.Tensor, bound: float,
                     n_batch: int) -> torch.Tensor:
    """PVP's ``J_PV = (1/N) Σ_i I_i [(Q(s, a_h) − B)² + (Q(s, a_n) + B)²]`` (equation:proxy-q-labeling),
    per critic, summed over the critics."""
    per_step = (q_human - bound).pow(2) + (q_novice + bound).pow(2)
    return (intervene * per_step).sum(dim=-1).div(n_batch).sum()


def cql_loss(q_human: torch.Tensor, q_novice: torch.Tensor, intervene: torch.Tensor, n_batch: int) -> torch.Tensor:
    """``J_CQL = (1/N) Σ_i I_i [Q(s, a_n) − Q(s, a_h)]`` (paper §4.2 "Connection to CQL"; HACO's proxy
    term), per critic, summed over the critics."""
    return (intervene * (q_novice - q_human)).sum(dim=-1).div(n_batch).sum()


def proxy_loss(kind: str, q_human: torch.Tensor, q_novice: torch.Tensor, intervene: torch.Tensor,
               bound: float, n_batch: int) -> torch.Tensor:
    """The proxy term of a variant: ``"pv"`` (:func:`proxy_value_loss`) or ``"cql"`` (:func:`cql_loss`)."""
    if kind == "pv":
        return proxy_value_loss(q_human, q_novice, intervene, bound, n_batch)
    if kind == "cql":
        return cql_loss(q_human, q_novice, intervene, n_batch)
    raise ValueError(f"unknown proxy loss {kind!r}; use 'pv' or 'cql'")


def intervention_cost(intervene: torch.Tensor, action_human: torch.Tensor, action_novice: torch.Tensor,
                      kind: str) -> torch.Tensor:
    """HACO's intervention cost of each step: ``I`` ("unit") or ``I · (1 − cos(a_h, a_n))`` ("cosine")."""
    if kind == "unit":
        return intervene
    return intervene * (1 - F.cosine_similarity(action_human, action_novice, dim=1, eps=1e-8))


def weighted_mean(per_step: torch.Tensor, weight: torch.Tensor | None = None) -> torch.Tensor:
    """``Σ_i w_i ℓ_i / Σ_i w_i`` (behaviour cloning, HG-DAgger; IWR's weights); the plain mean without ``weight``."""
    w = torch.ones_like(per_step) if weight is None else weight
    return (w * per_step).sum() / w.sum()
