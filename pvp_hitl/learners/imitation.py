"""The imitation baselines of Table 1 as flags of one learner (paper §5.1, "Baselines").

``bc``         behaviour cloning on N expert demonstration steps, trained offline;
``hg-dagger``  human-gated DAgger (Kelly et al., 2019): cloning of the human-controlled steps only,
               aggregated over the run while the human intervenes as usual;
``iwr``        intervention weighted regression (Mandlekar et al., 2020): cloning of every step,
               the human steps up-weighted by the novice/human count ratio.

Loss for one batch of behaviour transitions ``(s_i, a_i, I_i)``::

    ℓ_i = −log softmax(f(s_i))[a_i]           discrete: MiniGrid CNN, categorical head
    ℓ_i = mean_k (μ(s_i)_k − a_i,k)²           continuous: MLP with a tanh output, deterministic
    J   = Σ_i w_i ℓ_i / Σ_i w_i,   w_i = 1, except IWR: w_i = n_novice / n_human where I_i = 1

with ``a = a_h`` on the human steps. n_novice and n_human count the whole replay buffer (all data
seen so far), so each group contributes about half of the loss, which is IWR's intent. The novice
is ``argmax_a f(s, a)`` or ``μ(s)``: deterministic, as PVP's. There is no value function, so
``q_values`` is NaN.

``bc`` runs the ordinary training loop: the human takes over at every step
(:func:`make_demonstrator`), so ``steps.csv`` holds the N demonstration steps with ``intervene = 1``
and the counters of ``summary.json`` count them as human data (rate 1.0, as Table 1's "30K (1.0)");
``learning_starts = N`` and ``gradient_steps`` = the offline budget (``bc_epochs`` passes) make the
loop take every gradient step at once, after the last demonstration, on the fixed data set
(:func:`offline_config`). Then the standard evaluation runs. The demonstrations of a simulated human
are its own actions in control: the (profiled) expert's, violating with probability ε.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from human_models import Decision, SimulatedHuman, make_profile
from pvp_hitl.learners.variants import Variant, resolve_learner_config
from pvp_hitl.learners.buffers import BalancedSampler, Batch
from pvp_hitl.config import LearnerConfig, RunConfig
from pvp_hitl.learners.networks import Actor, MiniGridCNN
from pvp_hitl.learners.optim import FlatAdam

BC_EPOCHS = 20  # default offline budget of bc: passes over the demonstrations


def iwr_weights(intervene: torch.Tensor, n_novice: float, n_human: float) -> torch.Tensor:
    """IWR's per-step weights: ``n_novice / n_human`` on human steps, 1 elsewhere (all 1 while one
    of the two counts is 0)."""
    ratio = n_novice / n_human if n_novice > 0 and n_human > 0 else 1.0
    return torch.where(intervene > 0, torch.full_like(intervene, ratio), torch.ones_like(intervene))


class ImitationLearner:
    """The one imitation learner; ``variant`` picks BC, HG-DAgger or IWR.

    Args:
        obs_shape: the observation shape ((7, 7, 3) MiniGrid map, or a state vector).
        action_space: ``Discrete(n)`` or ``Box(-1, 1, (k,))``.
        cfg: resolved hyper-parameters (``lr``, ``hidden``).
        variant: the algorithm's flags (see :mod:`pvp_hitl.learners.variants`).
        seed: seeds the initial weights and the batch sampling.
    """

    def __init__(
        self, obs_shape: tuple[int, ...], action_space: Any, cfg: LearnerConfig, variant: Variant, seed: int
    ) -> None:
        torch.manual_seed(seed)
        self.cfg, self.variant = cfg, variant
        self.discrete = hasattr(action_space, "n")
        if self.discrete:
            self.policy: torch.nn.Module = MiniGridCNN(int(action_space.n), tuple(obs_shape))
        else:
            self.policy = Actor(int(np.prod(obs_shape)), int(np.prod(action_space.shape)), tuple(cfg.hidden))
        self.opt = FlatAdam(self.policy.parameters(), cfg.lr)
        self.generator = torch.Generator().manual_seed(seed)
        self.rng = np.random.default_rng(seed)
        self.n_updates = 0
        self.nonfinite = torch.zeros((), dtype=torch.bool)
        self._sampler: BalancedSampler | None = None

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
        if self.discrete:
            per_step = F.cross_entropy(out, b.action, reduction="none")
        else:
            per_step = (out - b.action).pow(2).mean(dim=1)
        w = iwr_weights(b.intervene, *self.counts(b)) if self.variant.weighted else torch.ones_like(per_step)
        loss = (w * per_step).sum() / w.sum()
        return loss, {"bc": loss.detach()}

    def update(self, b: Batch) -> dict[str, torch.Tensor]:
        loss, terms = self.loss(b)
        self.opt.zero_grad()
        loss.backward()
        self.opt.step()
        self.n_updates += 1
        self.nonfinite |= ~torch.isfinite(loss)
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


# -- bc: demonstrations, then offline training ------------------------------------------------------
def offline_config(cfg: RunConfig, v: Variant) -> None:
    """Turn ``cfg`` (in place) into bc's run: N = ``learner.bc_demo_steps`` (default: ``steps``)
    demonstration steps (``steps`` = N); updates only after the last one (``learning_starts`` = N);
    an offline budget of ``gradient_steps`` = ⌈bc_epochs · N / batch_size⌉ updates (``bc_epochs``
    default :data:`BC_EPOCHS`); only the final evaluation (``eval.every = 0``: the policy does not
    change while the demonstrations are collected). Idempotent: a resumed run resolves the same."""
    lc = cfg.learner
    n = cfg.steps if lc.bc_demo_steps is None else lc.bc_demo_steps
    epochs = BC_EPOCHS if lc.bc_epochs is None else lc.bc_epochs
    for name, value in (("bc_demo_steps", n), ("bc_epochs", epochs)):
        if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
            raise ValueError(f"learner.{name} must be a positive integer, got {value!r}")
    batch = resolve_learner_config(lc, v).batch_size
    cfg.steps = n
    cfg.learner = replace(lc, bc_demo_steps=n, bc_epochs=epochs, learning_starts=n,
                          gradient_steps=math.ceil(epochs * n / batch))
    cfg.eval.every = 0


class SimulatedDemonstrator:
    """A simulated human driving alone (bc's demonstrations): in control at every step, each action
    a violating one with probability ε (when one exists), otherwise the expert's action through the
    device profile — the simulated human's own action model while it is in control."""

    def __init__(self, human: SimulatedHuman, seed: int | None) -> None:
        self.expert, self.oracle, self.epsilon = human.expert, human.oracle, human.epsilon
        self._profile = make_profile(human.profile_name)
        self._seed = seed
        self._rng = np.random.default_rng(seed)

    def reset(self, *, seed: int | None = None) -> None:
        if seed is not None:
            self._rng = np.random.default_rng([seed, 0 if self._seed is None else self._seed])
        if self._profile is not None:
            self._profile.reset()

    def act(self, observation: Any, novice_action: Any, state: Any) -> Decision:
        if self.epsilon > 0 and self._rng.random() < self.epsilon:
            bad = self.oracle.violating_action(state, self._rng)
            if bad is not None:
                return Decision(True, bad)
        action = self.expert(state)
        return Decision(True, action if self._profile is None else self._profile(action, self._rng))


class AlwaysIntervene:
    """Any other human (a real device) demonstrating: its action is applied at every step."""

    def __init__(self, human: Any) -> None:
        self.human = human

    def bind(self, task: Any) -> None:
        if hasattr(self.human, "bind"):
            self.human.bind(task)

    def reset(self, *, seed: int | None = None) -> None:
        self.human.reset(seed=seed)

    def act(self, observation: Any, novice_action: Any, state: Any) -> Decision:
        return Decision(True, self.human.act(observation, novice_action, state).action)

    def close(self) -> None:
        if hasattr(self.human, "close"):
            self.human.close()


def make_demonstrator(human: Any, seed: int | None = None) -> Any:
    """bc's human: the configured human, taking over at every step."""
    return SimulatedDemonstrator(human, seed) if isinstance(human, SimulatedHuman) else AlwaysIntervene(human)
