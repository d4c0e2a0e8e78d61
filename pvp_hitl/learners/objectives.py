"""Each value learner's objective, written once for one run and for K runs stacked (docs/design.md, "The learners"
and "The batched engine").

J = J_TD + pv_coefficient · J_proxy (eq:pvp-main-loss), with the terms of :mod:`pvp_hitl.learners.losses`. Every
input has a leading K axis, one slice per run: the batched engine passes its K runs, a single learner passes
K = 1 (:func:`as_stack`, views of its batch) and takes the one value. Each function returns the loss of every run
(K,) and its terms ``{"td": (K,), proxy: (K,)}`` (the proxy named ``"pv"`` or ``"cql"``); the sum over runs is
what a stacked group differentiates, so each run's gradient is its own. Where the Q values come from (one network,
K networks stacked, the rows a learner lays out) is the caller's; what is computed from them is here.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import fields

import torch

from pvp_hitl.config import LearnerConfig
from pvp_hitl.learners.buffers import Batch
from pvp_hitl.learners.losses import proxy_loss, released_proxy_value_loss, takeover_label, td_loss, td_target
from pvp_hitl.learners.variants import Variant


def as_stack(b: Batch) -> Batch:
    """``b`` as a stack of one run: every field with a leading axis of length 1 (views, no copies)."""
    return Batch(*(None if x is None else x.unsqueeze(0) for x in (getattr(b, f.name) for f in fields(Batch))))


def stack_batches(batches: Sequence[Batch | None], device: torch.device) -> Batch:
    """The runs' batches stacked along a leading K axis on ``device``; a run without a batch (None) gets zeros
    (its slice is left out of the update). At least one batch must be given."""
    ref = next(b for b in batches if b is not None)
    out = []
    for f in fields(Batch):
        first = getattr(ref, f.name)
        if first is None or any(b is not None and getattr(b, f.name) is None for b in batches):
            out.append(None)
            continue
        out.append(torch.stack([torch.zeros_like(first) if b is None else getattr(b, f.name)
                                for b in batches]).to(device))
    return Batch(*out)


def _compose(cfg: LearnerConfig, td: torch.Tensor | None, proxy: tuple[str, torch.Tensor] | None, k: int,
             device: torch.device) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """J = J_TD + pv_coefficient · J_proxy per run, from the terms a variant has (eq:pvp-main-loss)."""
    terms: dict[str, torch.Tensor] = {}
    loss = torch.zeros(k, device=device)
    if td is not None:
        terms["td"] = td
        loss = loss + td
    if proxy is not None:
        terms[proxy[0]] = proxy[1]
        loss = loss + cfg.pv_coefficient * proxy[1]
    return loss, terms


def dqn_objective(v: Variant, cfg: LearnerConfig, q_all: torch.Tensor, next_q_all: torch.Tensor | None, b: Batch,
                  differ: torch.Tensor) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """DQN's J with y = r + γ (1 − done) max_a' Q̂(s', a') (:mod:`pvp_hitl.learners.dqn`).

    Args:
        q_all: Q(s, ·) of the online network, (K, B, n_actions).
        next_q_all: Q̂(s', ·) of the target network (K, B, n_actions), no gradient; None for a variant without TD.
        b: the batches, each field (K, B, ...).
        differ: the overlap mask 1[a_h ≠ a_n] of every row (K, B).

    J_TD carries ½ (``td_loss``'s kind), or, for the NeurIPS release (``pvp-released``), its ``smooth_l1_loss``
    without the ½; the release's proxy label is I' = I · (1 − takeover_start).
    """
    td = proxy = None
    if v.td:
        target = td_target(next_q_all.amax(dim=2), b.done, cfg.gamma, b.reward if v.reward else None)
        q_behavior = q_all.gather(2, b.action[..., None]).squeeze(2)
        mask = 1 - b.takeover_start if cfg.stop_td_at_takeover_start else None
        scale, kind = (1.0, "huber") if v.released else (0.5, cfg.td_loss)
        td = td_loss(q_behavior, target, mask, scale=scale, kind=kind, keep=1)
    if v.proxy is not None:
        q_human = q_all.gather(2, b.action_human[..., None]).squeeze(2)
        q_novice = q_all.gather(2, b.action_novice[..., None]).squeeze(2)
        label = takeover_label(b.intervene, b.takeover_start) if v.released else b.intervene
        proxy = (v.proxy, proxy_loss(v.proxy, q_human, q_novice, label, cfg.q_value_bound, q_all.shape[1], differ,
                                     keep=1))
    return _compose(cfg, td, proxy, q_all.shape[0], q_all.device)


def td3_objective(v: Variant, cfg: LearnerConfig, *, next_q: torch.Tensor, b: Batch, n_batch: int,
                  q_behavior: torch.Tensor | None, q_human: torch.Tensor | None = None,
                  q_novice: torch.Tensor | None = None, label: torch.Tensor | None = None,
                  differ: torch.Tensor | None = None) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """TD3's J over the twin critics, y = r + γ (1 − done) min_j Q̂_j(s', μ̂(s') + ξ) (:mod:`pvp_hitl.learners.td3`).

    Args:
        next_q: both target critics at (s', μ̂(s') + ξ), (K, 2, B), no gradient.
        b: the batches, each field (K, B, ...): ``done``, ``reward``, ``takeover_start``.
        n_batch: the batch size N the proxy term is averaged over.
        q_behavior: both critics' Q(s, a), (K, 2, B) (None: a variant without TD and its proxy rows given).
        q_human, q_novice: both critics' Q(s, a_h) and Q(s, a_n) on the proxy rows (K, 2, n): the intervened rows
            (padding allowed, with ``label`` 0); for the NeurIPS release every row, ``q_human`` unused.
        label: the proxy label of each proxy row (K, n): I, or the release's I' (every row).
        differ: the overlap mask of each proxy row (K, n).
    """
    td = proxy = None
    if v.td:
        target = td_target(next_q.amin(dim=1), b.done, cfg.gamma, b.reward if v.reward else None)
        mask = (1 - b.takeover_start).unsqueeze(1) if cfg.stop_td_at_takeover_start else None
        td = td_loss(q_behavior, target.unsqueeze(1), mask, scale=0.5, kind=cfg.td_loss, keep=1)
    if v.released:
        proxy = ("pv", released_proxy_value_loss(q_behavior, q_novice, label.unsqueeze(1), cfg.q_value_bound, keep=1))
    elif v.proxy is not None:
        proxy = (v.proxy, proxy_loss(v.proxy, q_human, q_novice, label.unsqueeze(1), cfg.q_value_bound, n_batch,
                                     differ.unsqueeze(1), keep=1))
    return _compose(cfg, td, proxy, next_q.shape[0], next_q.device)


__all__ = ["as_stack", "dqn_objective", "stack_batches", "td3_objective"]
