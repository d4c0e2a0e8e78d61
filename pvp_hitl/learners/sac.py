"""SAC (Haarnoja et al., 2018) with the human-in-the-loop terms of HACO and of "PVP w/ SP", and
SAC-Lag's multiplier, as flags (paper §5.1 baselines, §5.4 "Stochastic policy", appendix F's HACO table).

For one batch, with ``a', log π(a'|s')`` drawn from the current actor at ``s'`` (``a' = tanh μ(s')``
and no entropy term for a deterministic novice), each twin critic ``Q_i`` minimises::

    y     = r + γ (1 − done) (min_j Q̂_j(s', a') − α log π(a'|s'))      r = 0: reward-free
    J_TD  with the factor ½                                              (losses.td_loss)
    J_PV  for pvp-sp (PVP's proxy-value loss)                            (losses.proxy_value_loss)
    J_CQL for HACO's proxy term, weighted by ``pv_coefficient`` (HACO's "CQL loss temperature" 1.0)

with ``m = 1 − takeover_start`` when ``stop_td_at_takeover_start`` (pvp-sp, as PVP-TD3) and 1
otherwise (HACO). The cost critics ``Q^C_j`` (twin for ``haco``, one for ``haco-pvp-repo`` and
SAC-Lag) learn a discounted cost on the action ``a_c``::

    c     = HACO: losses.intervention_cost ("cosine-start": T · (1 − cos(a_h, a_n)), the default of
            haco; "unit": I, the default of haco-pvp-repo); SAC-Lag: the task's safety cost
    a_c   = a_n (haco: Li et al. learn Q^C on the novice action) or a (haco-pvp-repo, SAC-Lag)
    y_C   = c + γ (1 − done) min_j Q̂^C_j(s', a')          (no entropy term)
    J_C   = ½ · Σ_j mean[ (Q^C_j(s, a_c) − y_C)² ]

The actor, with ``a = tanh(μ(s) + σ(s) ξ)`` reparameterised (``a = tanh μ(s)`` if deterministic),
minimises ``J_π = mean[ α log π(a|s) − min_i Q_i(s, a) + λ min_j Q^C_j(s, a) ]`` (no Q^C term without a
cost critic; λ = 1 for HACO, SAC-Lag's learned multiplier, updated after the actor by
``losses.lagrange_loss`` against ``cost_limit``, log λ starting at 0) and the
temperature ``J_α = −mean[ log α · (log π(a|s) + H̄) ]`` with ``H̄ = −dim(A)``, α starting at 1. One
gradient step updates critics, actor and temperature, then polyak-averages the target critics.
The novice samples ``a ~ π(·|s)`` while training (``explore``) and acts with ``tanh μ(s)`` when
evaluated; "w/o SP" (``stochastic=False``) is deterministic throughout.

Which HACO is reproduced: ``haco`` follows Li et al. (2022) and their code (decisionforce/HACO,
``haco/algo/haco/haco.py``): reward-free twin Q on the behaviour action with ½·MSE, the proxy term
−I·(Q(s, a) − Q(s, a_n)), twin cost critics learned on the novice action with the min over them in
the target and in the actor, the cost 1 − cos(a_h, a_n) at a takeover start, α log π − Q + Q^C.
Remaining differences: the proxy weight is appendix F's "CQL loss temperature" 1.0, while HACO's
code defaults to 10; the learning rates are appendix F's 3e-4 (some of HACO's configs use 1e-4);
the temperature is learned with target entropy −dim A; HACO's takeover cost is computed by its
environment wrapper, ours from the logged (a_h, a_n, takeover start) of the shared-control record.
``haco-pvp-repo`` is the PVP repository's rewrite (unit cost on every takeover step, one cost
critic on the behaviour action).
"""

from __future__ import annotations

import copy
import math

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from pvp_hitl.config import LearnerConfig
from pvp_hitl.learners.base import LearnerBase
from pvp_hitl.learners.buffers import Batch
from pvp_hitl.learners.losses import (
    INTERVENTION_COSTS,
    actions_differ,
    intervention_cost,
    lagrange_loss,
    proxy_loss,
    sac_actor_loss,
    td_loss,
    td_target,
    temperature_loss,
)
from pvp_hitl.learners.networks import TwinCritic, mlp
from pvp_hitl.learners.optim import FlatAdam, flat_target, polyak
from pvp_hitl.learners.variants import Variant

LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0


class GaussianActor(nn.Module):
    """Tanh-squashed Gaussian policy: an MLP trunk (256×2, ReLU) with a mean and a log-std head."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: tuple[int, ...] = (256, 256)) -> None:
        super().__init__()
        sizes = [obs_dim, *hidden]
        self.trunk = nn.Sequential(mlp(sizes), nn.ReLU()) if hidden else nn.Identity()
        self.mean = nn.Linear(sizes[-1], act_dim)
        self.log_std = nn.Linear(sizes[-1], act_dim)

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        h = self.trunk(obs)
        return self.mean(h), self.log_std(h).clamp(LOG_STD_MIN, LOG_STD_MAX)

    def sample(self, obs: torch.Tensor, noise: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``a = tanh(μ + σ ξ)`` for the standard normal ``noise`` ξ, and ``log π(a|s)`` (B,)."""
        mean, log_std = self(obs)
        u = mean + log_std.exp() * noise
        log_prob = (-0.5 * noise.pow(2) - log_std - 0.5 * math.log(2 * math.pi)).sum(-1)
        log_prob = log_prob - (2 * (math.log(2) - u - F.softplus(-2 * u))).sum(-1)  # log(1 − tanh(u)²)
        return torch.tanh(u), log_prob


class SACLearner(LearnerBase):
    """The one SAC learner; ``variant`` switches HACO's and PVP's terms on and off.

    Args:
        obs_dim, act_dim: flattened observation size and action size (actions in [-1, 1]).
        cfg: resolved hyper-parameters.
        variant: the algorithm's flags (see :mod:`pvp_hitl.learners.variants`).
        seed: seeds the initial weights, the policy noise in the losses and the acting noise.
    """

    def __init__(self, obs_dim: int, act_dim: int, cfg: LearnerConfig, variant: Variant, seed: int) -> None:
        if variant.cost_critic and variant.cost_signal == "intervention" and cfg.haco_cost not in INTERVENTION_COSTS:
            raise ValueError(f"learner.haco_cost must be one of {', '.join(INTERVENTION_COSTS)}, got {cfg.haco_cost!r}")
        torch.manual_seed(seed)
        self.cfg, self.variant = cfg, variant
        hidden = tuple(cfg.hidden)
        self.actor = GaussianActor(obs_dim, act_dim, hidden)
        self.critic = TwinCritic(obs_dim, act_dim, 2, hidden)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        critic_params = list(self.critic.parameters())
        self.cost_critic: TwinCritic | None = None
        if variant.cost_critic:
            self.cost_critic = TwinCritic(obs_dim, act_dim, variant.cost_critics, hidden)
            self.cost_critic_target = copy.deepcopy(self.cost_critic).requires_grad_(False)
            critic_params += list(self.cost_critic.parameters())
        self.log_alpha = torch.zeros(1, requires_grad=True)
        self.target_entropy = -float(act_dim)
        self.actor_opt = FlatAdam(self.actor.parameters(), cfg.lr, kernel=cfg.adam)
        self.critic_opt = FlatAdam(critic_params, cfg.lr, kernel=cfg.adam)  # the critics and, for HACO, the cost critic
        self.alpha_opt = FlatAdam([self.log_alpha], cfg.lr, kernel=cfg.adam)
        self.log_lagrange = torch.zeros(1, requires_grad=True)  # SAC-Lag's log λ (λ = 1 at the start)
        self.lagrange_opt = FlatAdam([self.log_lagrange], cfg.lagrange_lr or cfg.lr, kernel=cfg.adam)
        targets = [self.critic_target] + ([self.cost_critic_target] if self.cost_critic is not None else [])
        self._target_flat = flat_target(self.critic_opt, nn.ModuleList(targets))
        self._actor_params = list(self.actor.parameters())
        self.generator = torch.Generator().manual_seed(seed)
        self.rng = np.random.default_rng(seed)
        self.act_dim = act_dim
        self.n_updates = 0
        self.nonfinite = torch.zeros((), dtype=torch.bool)

    # -- acting -----------------------------------------------------------------------------------
    @torch.no_grad()
    def act(self, obs: np.ndarray, *, explore: bool, step: int) -> np.ndarray:
        """``a ~ π(·|s)`` while training a stochastic novice, else ``tanh μ(s)``."""
        mean, log_std = self.actor(torch.as_tensor(obs, dtype=torch.float32).reshape(1, -1))
        u = mean[0].numpy()
        if explore and self.variant.stochastic:
            u = u + np.exp(log_std[0].numpy()) * self.rng.standard_normal(self.act_dim)
        return np.tanh(u).astype(np.float32)

    def _policy(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """An action of the current policy with its log-probability (0 for a deterministic one)."""
        if not self.variant.stochastic:
            return torch.tanh(self.actor(obs)[0]), torch.zeros(obs.shape[0])
        return self.actor.sample(obs, torch.randn((obs.shape[0], self.act_dim), generator=self.generator))

    @property
    def alpha(self) -> torch.Tensor:
        return self.log_alpha.detach().exp()[0] if self.variant.stochastic else torch.zeros(())

    # -- learning ---------------------------------------------------------------------------------
    def critic_loss(self, b: Batch) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """J = J_TD + pv_coefficient · (J_PV or J_CQL) over the twin critics, + J_C for HACO."""
        cfg, v = self.cfg, self.variant
        obs, next_obs = b.obs.flatten(1).float(), b.next_obs.flatten(1).float()
        with torch.no_grad():
            next_action, next_log_prob = self._policy(next_obs)
            next_q = self.critic_target(next_obs, next_action).min(dim=0).values - self.alpha * next_log_prob
            target = td_target(next_q, b.done, cfg.gamma, b.reward if v.reward else None)
        terms: dict[str, torch.Tensor] = {}
        loss = torch.zeros(())
        if v.td:
            mask = 1 - b.takeover_start if cfg.stop_td_at_takeover_start else None
            terms["td"] = td_loss(self.critic(obs, b.action), target, mask, scale=0.5, kind=cfg.td_loss)
            loss = loss + terms["td"]
        if v.proxy is not None:
            q_human, q_novice = self.critic(obs, b.action_human), self.critic(obs, b.action_novice)
            terms[v.proxy] = proxy_loss(v.proxy, q_human, q_novice, b.intervene, cfg.q_value_bound, len(b),
                                        actions_differ(b.action_human, b.action_novice))
            loss = loss + cfg.pv_coefficient * terms[v.proxy]
        if self.cost_critic is not None:
            with torch.no_grad():
                if v.cost_signal == "safety":
                    cost = b.cost
                else:
                    cost = intervention_cost(b.intervene, b.takeover_start, b.action_human, b.action_novice,
                                             cfg.haco_cost)
                next_cost = self.cost_critic_target(next_obs, next_action).min(dim=0).values
                cost_target = td_target(next_cost, b.done, cfg.gamma, cost)
            cost_action = b.action_novice if v.cost_action == "novice" else b.action
            terms["cost"] = td_loss(self.cost_critic(obs, cost_action), cost_target, scale=0.5)
            loss = loss + terms["cost"]
        return loss, terms

    @property
    def lagrange(self) -> torch.Tensor:
        """The weight λ of Q^C in the actor loss: SAC-Lag's learned multiplier, 1 for HACO."""
        return self.log_lagrange.detach().exp()[0] if self.variant.lagrangian else torch.ones(())

    def actor_loss(self, b: Batch) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor | None]:
        """J_π = mean[α log π − min_i Q_i + λ min_j Q^C_j] on fresh policy actions; returns (J_π, log π,
        min_j Q^C_j (detached) or None)."""
        obs = b.obs.flatten(1).float()
        action, log_prob = self._policy(obs)
        cost_q = None if self.cost_critic is None else lambda: self.cost_critic(obs, action).min(dim=0).values
        loss, cost = sac_actor_loss(log_prob, self.alpha, lambda: self.critic(obs, action).min(dim=0).values, cost_q,
                                    self.lagrange if cost_q is not None else None)
        return loss, log_prob.detach(), None if cost is None else cost.detach()

    def update(self, b: Batch) -> dict[str, torch.Tensor]:
        """One gradient step of the critics, the actor and (stochastic novice) the temperature."""
        loss, terms = self.critic_loss(b)
        self._gradient_step(self.critic_opt, loss, max_grad_norm=self.cfg.max_grad_norm)
        actor_loss, log_prob, cost_value = self.actor_loss(b)
        self._gradient_step(self.actor_opt, actor_loss, self._actor_params)  # no critic weight gradients
        if self.variant.lagrangian:
            self._gradient_step(self.lagrange_opt, lagrange_loss(self.log_lagrange, cost_value, self.cfg.cost_limit))
            terms["lagrange"] = self.lagrange
        if self.variant.stochastic:
            alpha_loss = temperature_loss(self.log_alpha, log_prob, self.target_entropy)
            self._gradient_step(self.alpha_opt, alpha_loss)
            terms["alpha"] = self.alpha
        polyak(self.critic_opt.params, self._target_flat, self.cfg.tau)
        self.n_updates += 1
        self.flag_nonfinite(loss, actor_loss)
        terms["critic"], terms["actor"] = loss.detach(), actor_loss.detach()
        return terms

    @torch.no_grad()
    def q_values(self, b: Batch) -> tuple[float, float]:
        """Mean proxy Q_1 of the behaviour and of the novice actions on a batch."""
        obs = b.obs.flatten(1).float()
        return float(self.critic.q1(obs, b.action).mean()), float(self.critic.q1(obs, b.action_novice).mean())

    # -- checkpoints ------------------------------------------------------------------------------
    def _modules(self) -> tuple[str, ...]:
        extra = ("cost_critic", "cost_critic_target") if self.cost_critic is not None else ()
        return ("actor", "critic", "critic_target", *extra, "actor_opt", "critic_opt", "alpha_opt", "lagrange_opt")

    def state_dict(self) -> dict:
        return {**{name: getattr(self, name).state_dict() for name in self._modules()},
                "log_alpha": self.log_alpha.detach().clone(), "log_lagrange": self.log_lagrange.detach().clone(),
                "generator": self.generator.get_state(),
                "n_updates": self.n_updates}

    def load_state_dict(self, state: dict) -> None:
        for name in self._modules():
            getattr(self, name).load_state_dict(state[name])
        with torch.no_grad():
            self.log_alpha.copy_(state["log_alpha"])
            self.log_lagrange.copy_(state["log_lagrange"])
        self.generator.set_state(state["generator"])
        self.n_updates = int(state["n_updates"])

    def weights(self) -> dict[str, torch.Tensor]:
        """The online networks' parameters and the temperature."""
        nets = {"actor": self.actor, "critic": self.critic}
        if self.cost_critic is not None:
            nets["cost_critic"] = self.cost_critic
        out = {f"{n}.{k}": v for n, net in nets.items() for k, v in net.state_dict().items()}
        return {**out, "log_alpha": self.log_alpha.detach(), "log_lagrange": self.log_lagrange.detach()}
