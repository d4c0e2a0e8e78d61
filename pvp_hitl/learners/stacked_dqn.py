"""K DQN learners (PVP-DQN, its variants, the DQN baseline) updated as one stacked computation
(docs/design.md, "The batched engine"; the update is :mod:`pvp_hitl.learners.dqn`'s).

The MiniGrid CNN of every run is computed as :class:`~pvp_hitl.learners.networks.MiniGridCNN` does
(matmuls over gathered 2×2 patches), with one ``baddbmm`` over the K runs per layer. Every run
keeps its batches; the objective is the single learner's own (:func:`~pvp_hitl.learners.objectives.dqn_objective`).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch

from pvp_hitl.learners.buffers import Batch
from pvp_hitl.learners.dqn import DQNLearner
from pvp_hitl.learners.losses import actions_differ
from pvp_hitl.learners.networks import autocast, max_pool_2x2
from pvp_hitl.learners.objectives import dqn_objective, stack_batches
from pvp_hitl.learners.stacked import RunAdam, RunView, Stack, StackedAdam, check_same, polyak_runs, run_linear


def _conv(x: torch.Tensor, patches: torch.Tensor | None, weight: torch.Tensor, bias: torch.Tensor,
          relu: bool = True) -> torch.Tensor:
    """Every run's 2×2 convolution at the patches of its flat maps ``x`` (K, n, ·): (K, n, cells, out)."""
    k, n = x.shape[:2]
    p = x if patches is None else x.reshape(k * n, -1).index_select(1, patches)  # as the single run's gather
    w = weight.permute(0, 1, 3, 4, 2).reshape(k, weight.shape[1], -1)  # (K, out, dy·dx·channel)
    y = run_linear(bias.unsqueeze(1), p.reshape(k, -1, w.shape[2]), w)
    if relu:
        y = y.relu_()
    return y.view(k, n, -1, weight.shape[1])


class StackedDQN:
    """The group of ``learners`` (one per run, built as for a single run); :attr:`views` are the runs."""

    def __init__(self, learners: Sequence[DQNLearner]) -> None:
        check_same(learners)
        self.learners, self.k = list(learners), len(learners)
        self.cfg, self.variant = learners[0].cfg, learners[0].variant
        self.net = learners[0].q  # the patch indices (the same for every run)
        self.q = Stack([list(x.q.parameters()) for x in learners])
        self.q_target = Stack([list(x.q_target.parameters()) for x in learners], grads=False)
        self.opt = StackedAdam(self.q, self.cfg.lr, kernel=self.cfg.adam)
        for k, x in enumerate(learners):
            view = RunAdam(self.opt, k)
            view.load_state_dict(x.opt.state_dict())
            x.opt = view
        self.device = self.q.flat.device
        self.views = [RunView(x) for x in learners]

    def _forward(self, stack: Stack, obs: torch.Tensor) -> torch.Tensor:
        """Q of every run on its maps: (K, n, h, w, c) uint8 -> (K, n, n_actions)."""
        net, b = self.net, stack.blocks
        k, n = obs.shape[:2]
        x = obs.reshape(k, n, -1).float() * 0.1
        x = _conv(x, net.patches1, b[0], b[1], relu=False).view(k * n, 4, net.pooled, -1)
        x = max_pool_2x2(x).relu_()
        x = _conv(x.reshape(k, n, -1), net.patches2, b[2], b[3])
        x = _conv(x.reshape(k, n, -1), net.patches3, b[4], b[5])
        x = x.transpose(2, 3).reshape(k, n, -1)
        return run_linear(b[7].unsqueeze(1), x, b[6])

    def update(self, batches: Sequence[Batch | None]) -> list[dict[str, torch.Tensor] | None]:
        """One gradient step of every run whose batch is not None (:meth:`DQNLearner.update`, stacked)."""
        cfg, v, runs = self.cfg, self.variant, [k for k, b in enumerate(batches) if b is not None]
        if not runs:
            return [None] * self.k
        b = stack_batches(batches, self.device)
        with autocast(cfg.precision, self.device):
            q_all = self._forward(self.q, b.obs).float()
            next_q_all = None
            if v.td:
                with torch.no_grad():
                    next_q_all = self._forward(self.q_target, b.next_obs).float()
            differ = None
            if v.proxy is not None:
                ref = next(x for x in batches if x is not None)
                differ = torch.stack([actions_differ(x.action_human, x.action_novice) if x is not None else
                                      torch.zeros(len(ref)) for x in batches]).to(self.device)
            loss, terms = dqn_objective(v, cfg, q_all, next_q_all, b, differ)
        self.opt.minimize(loss, runs, cfg.max_grad_norm)
        out: list[dict[str, torch.Tensor] | None] = [None] * self.k
        for k in runs:
            x = self.learners[k]
            x.n_updates += 1
            x.flag_nonfinite(loss[k].detach())
            out[k] = {**{name: t[k].detach() for name, t in terms.items()}, "loss": loss[k].detach()}
        return out

    def end_of_step(self, runs: Sequence[int]) -> None:
        """Move the target networks of ``runs`` (the runs that updated at this environment step)."""
        if runs:
            polyak_runs(self.q, self.q_target, self.cfg.tau, runs)


__all__ = ["StackedDQN"]
