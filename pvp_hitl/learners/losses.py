"""Every loss of the paper, written once (docs/design.md, "The learners").

The value-based learners call these with their Q-values: DQN with one critic (shape ``(B,)``), TD3
and SAC with an ensemble (shape ``(n, B)``: each critic gets the loss, the results are summed over
critics). ``n_batch`` is the batch size N; a term that is non-zero only on some rows (the proxy
terms live on the intervened rows) may be given just those rows and still be averaged over N.

Per critic Q and batch of N transitions (the tex labels are those of the paper's source)::

    J_TD  = c · (1/N) Σ_i ρ(m_i (Q(s_i, a_i) − y_i))                       eq:td-learning
    y     = r + γ (1 − done) V̂(s')            (r = 0: reward-free PVP)
    J_PV  = (1/N) Σ_i I_i [(Q(s_i, a_h,i) − B)² + d_i (Q(s_i, a_n,i) + B)²]  equation:proxy-q-labeling
    J_CQL = (1/N) Σ_i I_i [Q(s_i, a_n,i) − Q(s_i, a_h,i)]                   §4.2, "Connection to CQL"
    J     = J_PV + J_TD                                                     eq:pvp-main-loss

with m the TD mask (0 at takeover starts when ``stop_td_at_takeover_start``), ρ the squared error
(or, as an option, the Huber loss of SB3's DQN) and c = ½ the TD scale of every learner (TD3's and
SAC's original implementations use ½·MSE; DQN uses it too, so that the PV and TD terms have the
same weight 1 : 1 in every learner as eq:pvp-main-loss writes them: J_PV is a sum of two squared
errors against labels, J_TD one squared error, and the ½ of J_TD matches the official PVP code's
weighting of TD3, whose J_TD carries ½). d_i = 1[a_h,i ≠ a_n,i] is the overlap mask of the official
PVP code: when the human's action equals the novice's, the −B label of the novice action would
cancel the +B label of the same action and pull Q(s, a) to 0, so only the +B term is kept (exact
equality, also for continuous actions: :func:`actions_differ`). HACO's intervention cost (Li et al.,
2022) and behaviour cloning's weighted regression are here too.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
import torch.nn.functional as F

from pvp_hitl.config import HACO_COSTS, TD_LOSSES


def td_target(next_value: torch.Tensor, done: torch.Tensor, gamma: float,
              reward: torch.Tensor | None = None) -> torch.Tensor:
    """``y = r + γ (1 − done) V̂(s')``; without ``reward`` the reward-free target of eq:td-learning."""
    target = gamma * (1 - done) * next_value
    return target if reward is None else reward + target


def _total(per_critic: torch.Tensor, keep: int) -> torch.Tensor:
    """The sum over the leading dims after the first ``keep`` (``keep = 1``: one loss per stacked run)."""
    if keep == 0:
        return per_critic.sum()
    return per_critic if per_critic.dim() == keep else per_critic.sum(dim=tuple(range(keep, per_critic.dim())))


def td_loss(q: torch.Tensor, target: torch.Tensor, mask: torch.Tensor | None = None,
            scale: float = 1.0, kind: str = "mse", keep: int = 0) -> torch.Tensor:
    """``J_TD = scale · mean_i ρ(m_i (Q_i − y_i))`` per critic, summed over the critics (eq:td-learning);
    ρ(x) = x² (``"mse"``) or the Huber loss with δ = 1 (``"huber"``, SB3 DQN's ``smooth_l1_loss``).
    ``keep`` leading dims are not summed (the batched engine's runs)."""
    error = q - target
    if mask is not None:
        error = mask * error
    if kind == "mse":
        per_step = error.pow(2)
    elif kind == "huber":
        per_step = F.huber_loss(error, torch.zeros_like(error), reduction="none", delta=1.0)
    else:
        raise ValueError(f"unknown TD loss {kind!r}; use one of {', '.join(TD_LOSSES)}")
    loss = _total(per_step.mean(dim=-1), keep)
    return loss if scale == 1.0 else scale * loss


def actions_differ(action_human: torch.Tensor, action_novice: torch.Tensor) -> torch.Tensor:
    """The overlap mask ``d = 1[a_h ≠ a_n]`` of each row, as a float (exact equality; for continuous
    actions all components equal)."""
    differ = action_human != action_novice
    if differ.dim() > 1:
        differ = differ.flatten(1).any(dim=1)
    return differ.to(torch.float32)


def proxy_value_loss(q_human: torch.Tensor, q_novice: torch.Tensor, intervene: torch.Tensor, bound: float,
                     n_batch: int, differ: torch.Tensor, keep: int = 0) -> torch.Tensor:
    """PVP's ``J_PV = (1/N) Σ_i I_i [(Q(s, a_h) − B)² + d_i (Q(s, a_n) + B)²]`` (equation:proxy-q-labeling),
    per critic, summed over the critics; ``differ`` is the overlap mask d (:func:`actions_differ`)."""
    per_step = (q_human - bound).pow(2) + differ * (q_novice + bound).pow(2)
    return _total((intervene * per_step).sum(dim=-1).div(n_batch), keep)


def takeover_label(intervene: torch.Tensor, takeover_start: torch.Tensor) -> torch.Tensor:
    """The NeurIPS release's proxy label I' = I · (1 − takeover_start): its environments report
    ``takeover = takeover and not takeover_start`` (metadriverse/pvp, ``human_in_the_loop_env.py`` and
    ``minigrid_env.py``), so the first step of a takeover is stored with the human data but carries no label."""
    return intervene * (1 - takeover_start)


def released_proxy_value_loss(q_behavior: torch.Tensor, q_novice: torch.Tensor, label: torch.Tensor, bound: float,
                              keep: int = 0) -> torch.Tensor:
    """The proxy-value term as the NeurIPS release computes it (metadriverse/pvp, ``pvp/pvp_td3.py``)::

        th.mean(I' * F.mse_loss(Q(s, a), B)) + th.mean(I' * F.mse_loss(Q(s, a_n), −B))

    ``F.mse_loss`` keeps its default mean reduction, so each squared error is averaged over *every* row of
    the batch and then scaled by the batch's label fraction ψ' = mean_i I'_i::

        J_PV' = ψ' · (1/N) Σ_i [(Q(s_i, a_i) − B)² + (Q(s_i, a_n,i) + B)²]

    with a the behaviour action (a_h on labelled rows, a_n on novice rows) and no overlap mask. Against
    equation:proxy-q-labeling (:func:`proxy_value_loss`): on a novice row (a = a_n) the two terms pull
    Q(s, a_n) towards 0, and a labelled row's terms weigh ψ' / N instead of 1 / N. Per critic, summed over
    the critics; ``label`` is :func:`takeover_label` (rows of the last axis)."""
    per_row = (q_behavior - bound).pow(2) + (q_novice + bound).pow(2)
    return _total(label.mean(dim=-1, keepdim=True) * per_row.mean(dim=-1, keepdim=True), keep)


def cql_loss(q_human: torch.Tensor, q_novice: torch.Tensor, intervene: torch.Tensor, n_batch: int,
             keep: int = 0) -> torch.Tensor:
    """``J_CQL = (1/N) Σ_i I_i [Q(s, a_n) − Q(s, a_h)]`` (paper §4.2 "Connection to CQL"; HACO's proxy
    term), per critic, summed over the critics."""
    return _total((intervene * (q_novice - q_human)).sum(dim=-1).div(n_batch), keep)


def proxy_loss(kind: str, q_human: torch.Tensor, q_novice: torch.Tensor, intervene: torch.Tensor,
               bound: float, n_batch: int, differ: torch.Tensor, keep: int = 0) -> torch.Tensor:
    """The proxy term of a variant: ``"pv"`` (:func:`proxy_value_loss`) or ``"cql"`` (:func:`cql_loss`,
    which is 0 where a_h = a_n by itself)."""
    if kind == "pv":
        return proxy_value_loss(q_human, q_novice, intervene, bound, n_batch, differ, keep)
    if kind == "cql":
        return cql_loss(q_human, q_novice, intervene, n_batch, keep)
    raise ValueError(f"unknown proxy loss {kind!r}; use 'pv' or 'cql'")


INTERVENTION_COSTS = HACO_COSTS  # declared with the config


def intervention_cost(intervene: torch.Tensor, takeover_start: torch.Tensor, action_human: torch.Tensor,
                      action_novice: torch.Tensor, kind: str) -> torch.Tensor:
    """HACO's intervention cost of each step: ``T · (1 − cos(a_h, a_n))`` with T the takeover start
    ("cosine-start", Li et al. 2022: charged once per takeover), ``I`` ("unit", the PVP repository's
    rewrite) or ``I · (1 − cos(a_h, a_n))`` ("cosine")."""
    if kind == "unit":
        return intervene
    gap = 1 - F.cosine_similarity(action_human, action_novice, dim=1, eps=1e-8)
    if kind == "cosine-start":
        return takeover_start * gap
    if kind == "cosine":
        return intervene * gap
    raise ValueError(f"unknown intervention cost {kind!r}; use one of {', '.join(INTERVENTION_COSTS)}")


def lagrange_loss(log_lagrange: torch.Tensor, cost_value: torch.Tensor, limit: float) -> torch.Tensor:
    """SAC-Lag's multiplier loss ``J(λ) = −λ · mean(Q^C(s, π(s)) − d)`` with ``λ = exp(log λ)``: descending it
    raises λ while the expected discounted cost exceeds the limit d and lowers it otherwise (dual ascent
    on the constraint ``E Q^C ≤ d``; Ha et al. 2020, Stooke et al. 2020)."""
    return -(log_lagrange.exp() * (cost_value.detach() - limit)).mean()


def weighted_mean(per_step: torch.Tensor, weight: torch.Tensor | None = None) -> torch.Tensor:
    """``Σ_i w_i ℓ_i / Σ_i w_i`` (behaviour cloning, HG-DAgger; IWR's weights); the plain mean without ``weight``."""
    w = torch.ones_like(per_step) if weight is None else weight
    return (w * per_step).sum() / w.sum()


def imitation_loss(out: torch.Tensor, action: torch.Tensor, discrete: bool,
                   weight: torch.Tensor | None = None) -> torch.Tensor:
    """The imitation learners' J = Σ w ℓ / Σ w (:func:`weighted_mean`) with ℓ the cross-entropy of the logits ``out``
    to the behaviour action (discrete) or the squared error of μ(s) to it, averaged over its dimensions."""
    if discrete:
        per_step = F.cross_entropy(out, action, reduction="none")
    else:
        per_step = (out - action).pow(2).mean(dim=1)
    return weighted_mean(per_step, weight)


def deterministic_actor_loss(q1: torch.Tensor) -> torch.Tensor:
    """TD3's actor loss J_π = −mean_i Q_1(s_i, μ(s_i)) over the last axis (one value per stacked run), in fp32."""
    return -q1.float().mean(dim=-1)


def sac_actor_loss(log_prob: torch.Tensor, alpha: torch.Tensor, q: Callable[[], torch.Tensor],
                   cost_q: Callable[[], torch.Tensor] | None = None,
                   lagrange: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor | None]:
    """SAC's actor loss J_π = mean[α log π − min_i Q_i + λ min_j Q^C_j] on fresh policy actions (the cost term for
    HACO and SAC-Lag only); returns J_π and min_j Q^C_j (None without it). ``q`` and ``cost_q`` compute the minima
    over the critics when called, after α log π, in the order the autograd graph was always built (a gradient that
    several branches feed is summed in the order they were built)."""
    per_step = alpha * log_prob - q()
    cost = None
    if cost_q is not None:
        cost = cost_q()
        per_step = per_step + lagrange * cost
    return per_step.mean(), cost


def temperature_loss(log_alpha: torch.Tensor, log_prob: torch.Tensor, target_entropy: float) -> torch.Tensor:
    """SAC's temperature loss J(α) = −mean[log α · (log π + H̄)] (Haarnoja et al. 2018b), H̄ the target entropy: log π
    detached, descending it raises α while the policy's entropy is below H̄."""
    return -(log_alpha * (log_prob + target_entropy)).mean()
