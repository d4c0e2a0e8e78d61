"""DQN (Mnih et al., 2015) with PVP as a small extension (paper Eq. 4, appendix F, MiniGrid).

Loss for one batch (:func:`~pvp_hitl.learners.objectives.dqn_objective`, shared with the batched engine; the terms
are :mod:`pvp_hitl.learners.losses`)::

    J = J_TD + pv_coefficient · J_PV (or J_CQL),   y = r + γ (1 − done) max_a' Q̂(s', a')

with J_TD carrying the factor ½ of every learner here (PV : TD = 1 : 1 as in TD3 and
eq:pvp-main-loss; losses.py states the convention), ρ the squared error or the Huber loss
(``td_loss``), r = 0 unless the variant uses the task reward and ``m = 1 − takeover_start`` if
``stop_td_at_takeover_start`` (off by default for DQN). J_PV drops the −B term where a_h = a_n (the
overlap mask). The gradient's norm is clipped to ``max_grad_norm`` if set. The novice is
``argmax_a Q(s, a)`` (no ε-greedy for PVP); the DQN baseline explores ε-greedily with a linear
schedule (``exploration_schedule``). The target network moves by polyak averaging once per
environment step (τ = 0.005, interval 1).
"""

from __future__ import annotations

import copy

import numpy as np
import torch

from pvp_hitl.config import LearnerConfig
from pvp_hitl.learners.base import LearnerBase
from pvp_hitl.learners.buffers import Batch
from pvp_hitl.learners.losses import actions_differ
from pvp_hitl.learners.networks import MiniGridCNN, autocast
from pvp_hitl.learners.objectives import as_stack, dqn_objective
from pvp_hitl.learners.optim import FlatAdam, flat_target, polyak
from pvp_hitl.learners.variants import Variant


class DQNLearner(LearnerBase):
    """The one DQN learner; ``variant`` switches PVP's terms on and off.

    Args:
        obs_shape: the (7, 7, 3) MiniGrid map shape.
        n_actions: number of discrete actions.
        cfg: resolved hyper-parameters.
        variant: the algorithm's flags (see :mod:`pvp_hitl.learners.variants`).
        seed: seeds the initial weights and the exploration.
        total_steps: the run's length (for the ε-greedy schedule).
    """

    def __init__(
        self, obs_shape: tuple[int, ...], n_actions: int, cfg: LearnerConfig, variant: Variant, seed: int,
        total_steps: int,
    ) -> None:
        torch.manual_seed(seed)
        self.cfg, self.variant, self.device = cfg, variant, torch.device(cfg.device)
        self.q = MiniGridCNN(n_actions, tuple(obs_shape)).to(self.device)
        self.q_target = copy.deepcopy(self.q).requires_grad_(False)
        self.opt = FlatAdam(self.q.parameters(), cfg.lr, kernel=cfg.adam)
        self._q_target_flat = flat_target(self.opt, self.q_target)
        self.generator = torch.Generator().manual_seed(seed)
        self.rng = np.random.default_rng(seed)
        self.n_actions = n_actions
        self.total_steps = total_steps
        self.n_updates = 0
        self.nonfinite = torch.zeros((), dtype=torch.bool, device=self.device)

    # -- acting -----------------------------------------------------------------------------------
    def epsilon(self, step: int) -> float:
        """The ε-greedy probability at ``step`` (linear over ``exploration_fraction`` of the run)."""
        cfg = self.cfg
        frac = min(step / max(cfg.exploration_fraction * self.total_steps, 1), 1.0)
        return cfg.exploration_initial_eps + frac * (cfg.exploration_final_eps - cfg.exploration_initial_eps)

    @torch.inference_mode()
    def act(self, obs: np.ndarray, *, explore: bool, step: int) -> int:
        if explore and self.rng.random() < self.epsilon(step):
            return int(self.rng.integers(self.n_actions))
        return int(self.q(torch.from_numpy(np.ascontiguousarray(obs))[None].to(self.device)).argmax(dim=1)[0])

    # -- learning ---------------------------------------------------------------------------------
    def loss(self, b: Batch) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """J = J_TD + pv_coefficient · (J_PV or J_CQL) (:func:`dqn_objective`, on a stack of this one run)."""
        q_all = self.q(b.obs)  # (B, n_actions)
        next_q_all = None
        if self.variant.td:
            with torch.no_grad():
                next_q_all = self.q_target(b.next_obs)[None]
        differ = actions_differ(b.action_human, b.action_novice)[None] if self.variant.proxy is not None else None
        loss, terms = dqn_objective(self.variant, self.cfg, q_all[None], next_q_all, as_stack(b), differ)
        return loss[0], {name: t[0] for name, t in terms.items()}

    def update(self, b: Batch) -> dict[str, torch.Tensor]:
        b = b.to(self.device)
        with autocast(self.cfg.precision, self.device):
            loss, terms = self.loss(b)
        self._gradient_step(self.opt, loss, max_grad_norm=self.cfg.max_grad_norm)
        self.n_updates += 1
        self.flag_nonfinite(loss)
        terms["loss"] = loss.detach()
        return terms

    def end_of_step(self) -> None:
        """Called once per environment step after its gradient steps: move the target network."""
        polyak(self.opt.params, self._q_target_flat, self.cfg.tau)

    @torch.no_grad()
    def q_values(self, b: Batch) -> tuple[float, float]:
        """Mean proxy Q of the behaviour and of the novice actions on a batch."""
        b = b.to(self.device)
        q_all = self.q(b.obs)
        return (float(q_all.gather(1, b.action[:, None]).mean()),
                float(q_all.gather(1, b.action_novice[:, None]).mean()))

    # -- checkpoints ------------------------------------------------------------------------------
    def state_dict(self) -> dict:
        return {"q": self.q.state_dict(), "q_target": self.q_target.state_dict(), "opt": self.opt.state_dict(),
                "generator": self.generator.get_state(), "n_updates": self.n_updates}

    def load_state_dict(self, state: dict) -> None:
        self.q.load_state_dict(state["q"])
        self.q_target.load_state_dict(state["q_target"])
        self.opt.load_state_dict(state["opt"])
        self.generator.set_state(state["generator"])
        self.n_updates = int(state["n_updates"])

    def weights(self) -> dict[str, torch.Tensor]:
        return {f"q.{k}": v for k, v in self.q.state_dict().items()}
