"""The imitation baselines of Table 1 as flags of one learner (paper §5.1, "Baselines").

``bc``         behaviour cloning on N expert demonstration steps, trained offline;
``hg-dagger``  human-gated DAgger (Kelly et al., 2019): cloning of the human-controlled steps only,
               aggregated over the run while the human intervenes as usual;
``iwr``        intervention weighted regression (Mandlekar et al., 2020): cloning of every step,
               the human steps up-weighted by the novice/human count ratio.

``hg-dagger`` and ``iwr`` follow the originals' round protocol (:mod:`pvp_hitl.learners.rounds`: a BC
warm start on demonstrations, then rounds of collection, retraining on the aggregate at each round
end, no update within a round); ``hg-dagger-online`` and ``iwr-online`` take the loop's gradient
steps at every environment step instead.

Loss for one batch of behaviour transitions ``(s_i, a_i, I_i)``::

    ℓ_i = −log softmax(f(s_i))[a_i]           discrete: MiniGrid CNN, categorical head
    ℓ_i = mean_k (μ(s_i)_k − a_i,k)²           continuous: MLP with a tanh output, deterministic
    J   = Σ_i w_i ℓ_i / Σ_i w_i,   w_i = 1, except IWR: w_i = n_novice / n_human where I_i = 1

with ``a = a_h`` on the human steps. n_novice and n_human count the whole replay buffer (all data
seen so far), so each group contributes about half of the loss, which is IWR's intent. The novice
is ``argmax_a f(s, a)`` or ``μ(s)``: deterministic, as PVP's. There is no value function, so
``q_values`` is NaN.

``bc`` runs the ordinary training loop: the human takes over at every step
(:func:`human_models.make_demonstrator`), so ``steps.csv`` holds the N demonstration steps with ``intervene = 1``
and the counters of ``summary.json`` count them as human data (rate 1.0, as Table 1's "30K (1.0)");
``learning_starts = N`` and ``gradient_steps`` = the offline budget (``bc_epochs`` passes) make the
loop take every gradient step at once, after the last demonstration, on the fixed data set
(:func:`pvp_hitl.learners.variants.resolve_run_config`). Then the standard evaluation runs. The
demonstrations of a simulated human are its own actions in control: the (profiled) expert's,
violating with probability ε.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from pvp_hitl.config import LearnerConfig
from pvp_hitl.learners.base import LearnerBase
from pvp_hitl.learners.buffers import BalancedSampler, Batch
from pvp_hitl.learners.losses import imitation_loss
from pvp_hitl.learners.networks import Actor, MiniGridCNN
from pvp_hitl.learners.optim import FlatAdam
from pvp_hitl.learners.rounds import retrain_steps, round_ends
from pvp_hitl.learners.variants import Variant


def iwr_weights(intervene: torch.Tensor, n_novice: float, n_human: float) -> torch.Tensor:
    """IWR's per-step weights: ``n_novice / n_human`` on human steps, 1 elsewhere (all 1 while one
    of the two counts is 0)."""
    ratio = n_novice / n_human if n_novice > 0 and n_human > 0 else 1.0
    return torch.where(intervene > 0, torch.full_like(intervene, ratio), torch.ones_like(intervene))


class ImitationLearner(LearnerBase):
    """The one imitation learner; ``variant`` picks BC, HG-DAgger or IWR.

    Args:
        obs_shape: the observation shape ((7, 7, 3) MiniGrid map, or a state vector).
        action_space: ``Discrete(n)`` or ``Box(-1, 1, (k,))``.
        cfg: resolved hyper-parameters (``lr``, ``hidden``).
        variant: the algorithm's flags (see :mod:`pvp_hitl.learners.variants`).
        seed: seeds the initial weights and the batch sampling.
        total_steps: the run's length (for the round protocol's last round end).
    """

    def __init__(
        self, obs_shape: tuple[int, ...], action_space: Any, cfg: LearnerConfig, variant: Variant, seed: int,
        total_steps: int | None = None,
    ) -> None:
        torch.manual_seed(seed)
        self.cfg, self.variant = cfg, variant
        self.discrete = isinstance(action_space, gym.spaces.Discrete)
        if self.discrete:
            self.policy: torch.nn.Module = MiniGridCNN(int(action_space.n), tuple(obs_shape))
        else:
            self.policy = Actor(int(np.prod(obs_shape)), int(np.prod(action_space.shape)), tuple(cfg.hidden))
        self.opt = FlatAdam(self.policy.parameters(), cfg.lr, kernel=cfg.adam)
        self.generator = torch.Generator().manual_seed(seed)
        self.rng = np.random.default_rng(seed)
        self.n_updates = 0
        self.nonfinite = torch.zeros((), dtype=torch.bool)
        self._sampler: BalancedSampler | None = None
        self._round_ends = round_ends(cfg, total_steps) if variant.rounds and total_steps else frozenset()

    def updates_at(self, step: int) -> int:
        """The round protocol: no update within a round, a retraining on the aggregate at each round end
        (:func:`~pvp_hitl.learners.rounds.retrain_steps`); the online variants: the loop's default."""
        if not self.variant.rounds:
            return super().updates_at(step)
        if step not in self._round_ends or self._sampler is None:
            return 0
        return retrain_steps(self.cfg, self._sampler.size)

    def bind(self, sampler: BalancedSampler) -> None:
        """Give IWR the replay data, whose novice/human counts set the weights."""
        self._sampler = sampler

    # -- acting -----------------------------------------------------------------------------------
    def _forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.policy(obs) if self.discrete else self.policy(obs.flatten(1).float())

    @torch.no_grad()
    def act(self, obs: np.ndarray, *, explore: bool, step: int) -> int | np.ndarray:
        """The deterministic novice: the most likely action, or μ(s)."""
        out = self._forward(torch.as_tensor(np.ascontiguousarray(obs))[None])
        return int(out.argmax(dim=1)[0]) if self.discrete else out[0].numpy().astype(np.float32)

    # -- learning ---------------------------------------------------------------------------------
    def counts(self, b: Batch) -> tuple[float, float]:
        """(n_novice, n_human) of the replay data (of the batch when no buffer is bound)."""
        if self._sampler is None:
            intervene = b.intervene
        else:
            buf = self._sampler.human  # one buffer: IWR samples uniformly from all data
            intervene = buf.data["intervene"][: buf.size]
            if self._sampler.balanced:
                intervene = torch.cat([intervene, self._sampler.novice.data["intervene"][: self._sampler.novice.size]])
        n_human = float(intervene.sum())
        return float(intervene.numel()) - n_human, n_human

    def loss(self, b: Batch) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """J = Σ w ℓ / Σ w (cross-entropy or squared error to the behaviour action)."""
        out = self._forward(b.obs)
        weight = iwr_weights(b.intervene, *self.counts(b)) if self.variant.weighted else None
        loss = imitation_loss(out, b.action, self.discrete, weight)
        return loss, {"bc": loss.detach()}

    def update(self, b: Batch) -> dict[str, torch.Tensor]:
        loss, terms = self.loss(b)
        self._gradient_step(self.opt, loss)
        self.n_updates += 1
        self.flag_nonfinite(loss)
        return terms

    def q_values(self, b: Batch) -> tuple[float, float]:
        """No value function: NaN, NaN (the eval table keeps its columns)."""
        return math.nan, math.nan

    # -- checkpoints ------------------------------------------------------------------------------
    def state_dict(self) -> dict:
        return {"policy": self.policy.state_dict(), "opt": self.opt.state_dict(),
                "generator": self.generator.get_state(), "n_updates": self.n_updates}

    def load_state_dict(self, state: dict) -> None:
        self.policy.load_state_dict(state["policy"])
        self.opt.load_state_dict(state["opt"])
        self.generator.set_state(state["generator"])
        self.n_updates = int(state["n_updates"])

    def weights(self) -> dict[str, torch.Tensor]:
        return {f"policy.{k}": v for k, v in self.policy.state_dict().items()}
