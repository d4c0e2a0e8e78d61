"""TD3 (Fujimoto et al., 2018) with PVP as a small extension (paper Eq. 4, appendix F).

Critic loss for one batch, for each of the twin critics Q_i::

    J_TD = 0.5 · mean[ m · (Q_i(s, a) − y)² ],  y = r + γ (1 − done) min_j Q̂_j(s', μ̂(s') + ξ)
    J_PV = mean[ I · ((Q_i(s, a_h) − B)² + (Q_i(s, a_n) + B)²) ]          (PVP, Eq. 3)
    J_CQL = mean[ I · (Q_i(s, a_n) − Q_i(s, a_h)) ]                       ("PVP w/ CQL", §4.2)

with r = 0 unless the variant uses the task reward, ``m = 1 − takeover_start`` when the TD loss is
masked at takeover starts (``stop_td_at_takeover_start``) and 1 otherwise, and ξ TD3's clipped
target-policy noise. The actor maximises Q_1(s, μ(s)) every ``policy_delay`` updates, after which
both target networks are moved by polyak averaging.
"""

from __future__ import annotations

import copy

import numpy as np
import torch

from pvp_hitl.algos import Variant
from pvp_hitl.buffers import Batch
from pvp_hitl.config import LearnerConfig
from pvp_hitl.networks import Actor, TwinCritic, polyak


class TD3Learner:
    """The one TD3 learner; ``variant`` switches PVP's terms on and off.

    Args:
        obs_dim, act_dim: flattened observation size and action size (actions in [-1, 1]).
        cfg: resolved hyper-parameters.
        variant: the algorithm's flags (see :mod:`pvp_hitl.algos`).
        seed: seeds the initial weights, the target noise and the exploration noise.
    """

    def __init__(self, obs_dim: int, act_dim: int, cfg: LearnerConfig, variant: Variant, seed: int) -> None:
        torch.manual_seed(seed)
        self.cfg, self.variant = cfg, variant
        self.actor = Actor(obs_dim, act_dim, tuple(cfg.hidden))
        self.critic = TwinCritic(obs_dim, act_dim, 2, tuple(cfg.hidden))
        self.actor_target = copy.deepcopy(self.actor).requires_grad_(False)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=cfg.lr, foreach=True)
        self.critic_opt = torch.optim.Adam(self.critic.parameters(), lr=cfg.lr, foreach=True)
        self.generator = torch.Generator().manual_seed(seed)
        self.rng = np.random.default_rng(seed)
        self.act_dim = act_dim
        self.n_updates = 0
        self.nonfinite = torch.zeros((), dtype=torch.bool)

    # -- acting -----------------------------------------------------------------------------------
    @torch.no_grad()
    def act(self, obs: np.ndarray, *, explore: bool, step: int) -> np.ndarray:
        """The deterministic novice μ(s); the TD3 baseline adds Gaussian noise and acts uniformly at
        random before ``learning_starts``."""
        if explore and step < self.cfg.learning_starts:
            return self.rng.uniform(-1, 1, self.act_dim).astype(np.float32)
        action = self.actor(torch.as_tensor(obs, dtype=torch.float32).reshape(1, -1))[0].numpy()
        if explore:
            action = np.clip(action + self.rng.normal(0, self.cfg.exploration_noise, self.act_dim), -1, 1)
        return action.astype(np.float32)

    # -- learning ---------------------------------------------------------------------------------
    def critic_loss(self, b: Batch) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """J = J_TD + pv_coefficient · (J_PV or J_CQL), summed over the twin critics."""
        cfg, v = self.cfg, self.variant
        obs, next_obs = b.obs.flatten(1).float(), b.next_obs.flatten(1).float()
        with torch.no_grad():
            noise = torch.randn(b.action.shape, generator=self.generator) * cfg.target_policy_noise
            next_action = (self.actor_target(next_obs) + noise.clamp(-cfg.target_noise_clip, cfg.target_noise_clip))
            next_q = self.critic_target(next_obs, next_action.clamp(-1, 1)).min(dim=0).values
            reward = b.reward if v.reward else torch.zeros_like(b.reward)
            target = reward + cfg.gamma * (1 - b.done) * next_q
        q_behavior = self.critic(obs, b.action)  # (2, B)
        terms = {}
        loss = torch.zeros(())
        if v.td:
            mask = 1 - b.takeover_start if cfg.stop_td_at_takeover_start else torch.ones_like(b.takeover_start)
            terms["td"] = 0.5 * (mask * (q_behavior - target)).pow(2).mean(dim=1).sum()
            loss = loss + terms["td"]
        if v.proxy is not None:
            q_human, q_novice = self.critic(obs, b.action_human), self.critic(obs, b.action_novice)
            if v.proxy == "pv":
                bound = cfg.q_value_bound
                per_step = (q_human - bound).pow(2) + (q_novice + bound).pow(2)
            else:
                per_step = q_novice - q_human
            terms[v.proxy] = (b.intervene * per_step).mean(dim=1).sum()
            loss = loss + cfg.pv_coefficient * terms[v.proxy]
        return loss, terms

    def update(self, b: Batch) -> dict[str, torch.Tensor]:
        """One gradient step of the critics (and, every ``policy_delay``, of the actor)."""
        loss, terms = self.critic_loss(b)
        self.critic_opt.zero_grad(set_to_none=True)
        loss.backward()
        self.critic_opt.step()
        self.n_updates += 1
        self.nonfinite |= ~torch.isfinite(loss)
        if self.n_updates % self.cfg.policy_delay == 0:
            obs = b.obs.flatten(1).float()
            actor_loss = -self.critic.q1(obs, self.actor(obs)).mean()
            self.actor_opt.zero_grad(set_to_none=True)
            actor_loss.backward()
            self.actor_opt.step()
            terms["actor"] = actor_loss.detach()
            polyak(self.critic, self.critic_target, self.cfg.tau)
            polyak(self.actor, self.actor_target, self.cfg.tau)
        terms["critic"] = loss.detach()
        return terms

    @torch.no_grad()
    def q_values(self, b: Batch) -> tuple[float, float]:
        """Mean proxy Q_1 of the behaviour and of the novice actions on a batch."""
        obs = b.obs.flatten(1).float()
        return float(self.critic.q1(obs, b.action).mean()), float(self.critic.q1(obs, b.action_novice).mean())

    # -- checkpoints ------------------------------------------------------------------------------
    def state_dict(self) -> dict:
        return {
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "actor_target": self.actor_target.state_dict(),
            "critic_target": self.critic_target.state_dict(),
            "actor_opt": self.actor_opt.state_dict(),
            "critic_opt": self.critic_opt.state_dict(),
            "generator": self.generator.get_state(),
            "n_updates": self.n_updates,
        }

    def load_state_dict(self, state: dict) -> None:
        for name in ("actor", "critic", "actor_target", "critic_target", "actor_opt", "critic_opt"):
            getattr(self, name).load_state_dict(state[name])
        self.generator.set_state(state["generator"])
        self.n_updates = int(state["n_updates"])

    def weights(self) -> dict[str, torch.Tensor]:
        """The online networks' parameters (what a trained policy is)."""
        return {**{f"actor.{k}": v for k, v in self.actor.state_dict().items()},
                **{f"critic.{k}": v for k, v in self.critic.state_dict().items()}}
