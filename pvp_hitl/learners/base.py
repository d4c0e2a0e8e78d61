"""What a learner provides to the training loop (docs/design.md, "The learners").

:class:`Learner` is the contract; :class:`LearnerBase` supplies the defaults of the optional
hooks, so the loop calls every method unconditionally.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
import torch

from pvp_hitl.learners.buffers import BalancedSampler, Batch


@runtime_checkable
class Learner(Protocol):
    """A learner trained by :class:`pvp_hitl.run.trainer.Trainer`.

    Attributes:
        rng: numpy generator of the acting noise (checkpointed by the trainer).
        generator: torch generator of the batch sampling and the losses' noise (in ``state_dict``).
        nonfinite: a bool tensor that turns True once a loss is NaN or infinite.
    """

    rng: np.random.Generator
    generator: torch.Generator
    nonfinite: torch.Tensor

    def act(self, obs: Any, *, explore: bool, step: int) -> Any:
        """The novice's action at ``obs`` (``explore``: the training-time behaviour, e.g. ε-greedy)."""
        ...

    def update(self, batch: Batch) -> dict[str, torch.Tensor]:
        """One gradient step; returns the loss terms (detached)."""
        ...

    def end_of_step(self) -> None:
        """Called once per environment step after its gradient steps (DQN moves its target here)."""
        ...

    def updates_at(self, step: int) -> int:
        """How many gradient steps to take after ``step`` environment steps (HG-DAgger's and IWR's
        rounds retrain only at round ends)."""
        ...

    def bind(self, sampler: BalancedSampler) -> None:
        """Called once with the replay data before training (IWR reads its novice/human counts)."""
        ...

    def q_values(self, batch: Batch) -> tuple[float, float]:
        """Mean proxy Q of the behaviour and of the novice actions on ``batch`` (NaN without a critic)."""
        ...

    def state_dict(self) -> dict[str, Any]:
        """Everything a checkpoint needs to continue exactly (networks, optimisers, generator)."""
        ...

    def load_state_dict(self, state: dict[str, Any]) -> None: ...

    def weights(self) -> dict[str, torch.Tensor]:
        """The online networks' parameters: what a trained policy is (``weights.pt``)."""
        ...


class LearnerBase:
    """Defaults of :class:`Learner`'s hooks and the NaN flag's bookkeeping."""

    nonfinite: torch.Tensor
    cfg: Any

    def updates_at(self, step: int) -> int:
        """``gradient_steps`` once ``learning_starts`` steps are done, 0 before (appendix F)."""
        return self.cfg.gradient_steps if step >= self.cfg.learning_starts else 0

    def end_of_step(self) -> None:  # noqa: B027 - a default; DQN overrides it
        """Nothing to do after an environment step."""

    def bind(self, sampler: BalancedSampler) -> None:  # noqa: B027 - a default; IWR overrides it
        """The learner does not read the replay data directly."""

    @staticmethod
    def _gradient_step(opt: Any, loss: torch.Tensor, inputs: list[torch.Tensor] | None = None,
                       max_grad_norm: float | None = None) -> None:
        """``zero_grad``, ``backward`` (into ``inputs`` only, if given), the gradient's global norm
        clipped to ``max_grad_norm`` (if given; ``opt`` is a :class:`~pvp_hitl.learners.optim.FlatAdam`
        whose gradient is one tensor) and ``step`` of ``opt``."""
        opt.zero_grad()
        loss.backward(inputs=inputs)
        if max_grad_norm is not None:
            with torch.no_grad():
                norm = opt.grad.norm()
                opt.grad.mul_((max_grad_norm / (norm + 1e-6)).clamp(max=1.0))
        opt.step()

    def flag_nonfinite(self, *losses: torch.Tensor) -> None:
        """Set :attr:`nonfinite` if any of ``losses`` is NaN or infinite (no host sync; the loop reads it at episode
        ends). Called by the learner's update, or by a stacked group's for each of its runs."""
        for loss in losses:
            self.nonfinite |= ~torch.isfinite(loss)
