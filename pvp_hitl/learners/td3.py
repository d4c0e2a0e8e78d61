"""TD3 (Fujimoto et al., 2018) with PVP as a small extension (paper Eq. 4, appendix F).

Critic loss for one batch, summed over the twin critics Q_i (:func:`~pvp_hitl.learners.objectives.td3_objective`,
shared with the batched engine; J_TD with the factor ½ of the original TD3)::

    J = J_TD + pv_coefficient · J_PV (or J_CQL),   y = r + γ (1 − done) min_j Q̂_j(s', μ̂(s') + ξ)

with r = 0 unless the variant uses the task reward, ``m = 1 − takeover_start`` when the TD loss is
masked at takeover starts (``stop_td_at_takeover_start``) and 1 otherwise, and ξ TD3's clipped
target-policy noise. The actor maximises Q_1(s, μ(s)) every ``policy_delay`` updates, after which
both target networks are moved by polyak averaging.
"""

from __future__ import annotations

import copy

import numpy as np
import torch

from pvp_hitl.config import LearnerConfig
from pvp_hitl.learners.base import LearnerBase
from pvp_hitl.learners.buffers import Batch
from pvp_hitl.learners.losses import actions_differ, deterministic_actor_loss, takeover_label
from pvp_hitl.learners.networks import Actor, TwinCritic, autocast
from pvp_hitl.learners.objectives import as_stack, td3_objective
from pvp_hitl.learners.optim import FlatAdam, flat_target, polyak
from pvp_hitl.learners.variants import Variant


class TD3Learner(LearnerBase):
    """The one TD3 learner; ``variant`` switches PVP's terms on and off.

    Args:
        obs_dim, act_dim: flattened observation size and action size (actions in [-1, 1]).
        cfg: resolved hyper-parameters.
        variant: the algorithm's flags (see :mod:`pvp_hitl.learners.variants`).
        seed: seeds the initial weights, the target noise and the exploration noise.
    """

    def __init__(self, obs_dim: int, act_dim: int, cfg: LearnerConfig, variant: Variant, seed: int) -> None:
        torch.manual_seed(seed)
        self.cfg, self.variant, self.device = cfg, variant, torch.device(cfg.device)
        self.actor = Actor(obs_dim, act_dim, tuple(cfg.hidden)).to(self.device)
        self.critic = TwinCritic(obs_dim, act_dim, 2, tuple(cfg.hidden)).to(self.device)
        self.actor_target = copy.deepcopy(self.actor).requires_grad_(False)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        self.actor_opt = FlatAdam(self.actor.parameters(), cfg.lr, kernel=cfg.adam)
        self.critic_opt = FlatAdam(self.critic.parameters(), cfg.lr, kernel=cfg.adam)
        self._actor_target_flat = flat_target(self.actor_opt, self.actor_target)
        self._critic_target_flat = flat_target(self.critic_opt, self.critic_target)
        self.generator = torch.Generator().manual_seed(seed)
        self.rng = np.random.default_rng(seed)
        self.act_dim = act_dim
        self._actor_params = list(self.actor.parameters())
        self.n_updates = 0
        self.nonfinite = torch.zeros((), dtype=torch.bool, device=self.device)

    # -- acting -----------------------------------------------------------------------------------
    @torch.inference_mode()
    def act(self, obs: np.ndarray, *, explore: bool, step: int) -> np.ndarray:
        """The deterministic novice μ(s); the TD3 baseline adds Gaussian noise and acts uniformly at
        random before ``learning_starts``."""
        if explore and step < self.cfg.learning_starts:
            return self.rng.uniform(-1, 1, self.act_dim).astype(np.float32)
        obs = torch.as_tensor(obs, dtype=torch.float32, device=self.device).reshape(1, -1)
        action = self.actor(obs)[0].cpu().numpy()
        if explore:
            action = np.clip(action + self.rng.normal(0, self.cfg.exploration_noise, self.act_dim), -1, 1)
        return action.astype(np.float32)

    # -- learning ---------------------------------------------------------------------------------
    def critic_loss(self, b: Batch) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """J = J_TD + pv_coefficient · (J_PV or J_CQL), summed over the twin critics (:func:`td3_objective`)."""
        cfg, v = self.cfg, self.variant
        obs, next_obs = b.obs.flatten(1).float(), b.next_obs.flatten(1).float()
        with torch.no_grad():
            noise = (torch.randn(b.action.shape, generator=self.generator) * cfg.target_policy_noise).to(self.device)
            next_action = (self.actor_target(next_obs) + noise.clamp(-cfg.target_noise_clip, cfg.target_noise_clip))
            next_q = self.critic_target(next_obs, next_action.clamp(-1, 1))
        q_behavior = q_human = q_novice = label = differ = None
        if v.proxy is None:
            (q_behavior,) = self._q((obs, b.action))
        elif v.released:  # the release's proxy term is on every row: Q(s, a) and Q(s, a_n) for all
            q_behavior, q_novice = self._q((obs, b.action), (obs, b.action_novice))
            label = takeover_label(b.intervene, b.takeover_start)
        else:  # the proxy term needs Q(s, a_h), Q(s, a_n) only where I = 1 (it is 0 elsewhere)
            human = b.intervene.nonzero().squeeze(1)
            obs_h, a_h, a_n = obs[human], b.action_human[human], b.action_novice[human]
            if not v.td:
                q_human, q_novice = self._q((obs_h, a_h), (obs_h, a_n))
            elif torch.equal(b.action[human], a_h):  # a = a_h there, so Q(s, a_h) is part of Q(s, a)
                q_behavior, q_novice = self._q((obs, b.action), (obs_h, a_n))
                q_human = q_behavior[:, human]
            else:
                q_behavior, q_human, q_novice = self._q((obs, b.action), (obs_h, a_h), (obs_h, a_n))
            label, differ = b.intervene[human], actions_differ(a_h, a_n)
        one = lambda x: None if x is None else x.unsqueeze(0)  # noqa: E731 - a stack of one run
        loss, terms = td3_objective(v, cfg, next_q=one(next_q), b=as_stack(b), n_batch=len(b),
                                    q_behavior=one(q_behavior), q_human=one(q_human), q_novice=one(q_novice),
                                    label=one(label), differ=one(differ))
        return loss[0], {name: t[0] for name, t in terms.items()}

    def _q(self, *pairs: tuple[torch.Tensor, torch.Tensor]) -> tuple[torch.Tensor, ...]:
        """The twin critics on several (observations, actions) sets in one batched call; (2, n_i) each."""
        if len(pairs) == 1:
            return (self.critic(*pairs[0]),)
        q = self.critic(torch.cat([o for o, _ in pairs]), torch.cat([a for _, a in pairs]))
        return q.split([len(o) for o, _ in pairs], dim=1)

    def update(self, b: Batch) -> dict[str, torch.Tensor]:
        """One gradient step of the critics (and, every ``policy_delay``, of the actor)."""
        b = b.to(self.device)
        with autocast(self.cfg.precision, self.device):
            loss, terms = self.critic_loss(b)
        self._gradient_step(self.critic_opt, loss, max_grad_norm=self.cfg.max_grad_norm)
        self.n_updates += 1
        self.flag_nonfinite(loss)
        if self.n_updates % self.cfg.policy_delay == 0:
            obs = b.obs.flatten(1).float()
            with autocast(self.cfg.precision, self.device):
                actor_loss = deterministic_actor_loss(self.critic.q1(obs, self.actor(obs)))
            self._gradient_step(self.actor_opt, actor_loss, self._actor_params)  # no critic weight gradients
            terms["actor"] = actor_loss.detach()
            polyak(self.critic_opt.params, self._critic_target_flat, self.cfg.tau)
            polyak(self.actor_opt.params, self._actor_target_flat, self.cfg.tau)
        terms["critic"] = loss.detach()
        return terms

    @torch.no_grad()
    def q_values(self, b: Batch) -> tuple[float, float]:
        """Mean proxy Q_1 of the behaviour and of the novice actions on a batch."""
        b = b.to(self.device)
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
