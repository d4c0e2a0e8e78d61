"""K DQN learners (PVP-DQN, its variants, the DQN baseline) updated as one stacked computation
(docs/design.md, "The batched engine"; the update is :mod:`pvp_hitl.learners.dqn`'s).

The MiniGrid CNN of every run is computed as :class:`~pvp_hitl.learners.networks.MiniGridCNN` does
(matmuls over gathered 2×2 patches), with one ``baddbmm`` over the K runs per layer. Every run
keeps its batches; the losses are :mod:`pvp_hitl.learners.losses` with ``keep = 1``.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch

from pvp_hitl.learners.buffers import Batch
from pvp_hitl.learners.dqn import DQNLearner
from pvp_hitl.learners.losses import actions_differ, proxy_loss, td_loss, td_target
from pvp_hitl.learners.networks import _MaxPool2x2, autocast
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
        x = _conv(x, net._patches1, b[0], b[1], relu=False).view(k * n, 4, net._pooled, -1)
        if x.requires_grad:
            x = _MaxPool2x2.apply(x)
        else:
            x = torch.maximum(torch.maximum(x[:, 0], x[:, 1]), torch.maximum(x[:, 2], x[:, 3]))
        x = x.relu_()
        x = _conv(x.reshape(k, n, -1), net._patches2, b[2], b[3])
        x = _conv(x.reshape(k, n, -1), net._patches3, b[4], b[5])
        x = x.transpose(2, 3).reshape(k, n, -1)
        return run_linear(b[7].unsqueeze(1), x, b[6])

    def _stack(self, batches: Sequence[Batch | None], get) -> torch.Tensor:
        ref = get(next(b for b in batches if b is not None))
        return torch.stack([torch.zeros_like(ref) if b is None else get(b) for b in batches]).to(self.device)

    def update(self, batches: Sequence[Batch | None]) -> list[dict[str, torch.Tensor] | None]:
        """One gradient step of every run whose batch is not None (:meth:`DQNLearner.update`, stacked)."""
        cfg, v, runs = self.cfg, self.variant, [k for k, b in enumerate(batches) if b is not None]
        if not runs:
            return [None] * self.k
        s = lambda get: self._stack(batches, get)  # noqa: E731
        with autocast(cfg.precision, self.device):
            q_all = self._forward(self.q, s(lambda b: b.obs)).float()
            terms: dict[str, torch.Tensor] = {}
            loss = torch.zeros(self.k, device=self.device)
            if v.td:
                with torch.no_grad():
                    next_q = self._forward(self.q_target, s(lambda b: b.next_obs)).float().amax(dim=2)
                    reward = s(lambda b: b.reward) if v.reward else None
                    target = td_target(next_q, s(lambda b: b.done), cfg.gamma, reward)
                q_behavior = q_all.gather(2, s(lambda b: b.action)[..., None]).squeeze(2)
                mask = 1 - s(lambda b: b.takeover_start) if cfg.stop_td_at_takeover_start else None
                terms["td"] = td_loss(q_behavior, target, mask, scale=0.5, kind=cfg.td_loss, keep=1)
                loss = loss + terms["td"]
            if v.proxy is not None:
                a_h, a_n = s(lambda b: b.action_human), s(lambda b: b.action_novice)
                q_human = q_all.gather(2, a_h[..., None]).squeeze(2)
                q_novice = q_all.gather(2, a_n[..., None]).squeeze(2)
                differ = s(lambda b: actions_differ(b.action_human, b.action_novice))
                terms[v.proxy] = proxy_loss(v.proxy, q_human, q_novice, s(lambda b: b.intervene), cfg.q_value_bound,
                                            q_all.shape[1], differ, keep=1)
                loss = loss + cfg.pv_coefficient * terms[v.proxy]
        self.opt.minimize(loss, runs, cfg.max_grad_norm)
        out: list[dict[str, torch.Tensor] | None] = [None] * self.k
        for k in runs:
            x = self.learners[k]
            x.n_updates += 1
            x._flag_nonfinite(loss[k].detach())
            out[k] = {**{name: t[k].detach() for name, t in terms.items()}, "loss": loss[k].detach()}
        return out

    def end_of_step(self, runs: Sequence[int]) -> None:
        """Move the target networks of ``runs`` (the runs that updated at this environment step)."""
        if runs:
            polyak_runs(self.q, self.q_target, self.cfg.tau, runs)


__all__ = ["StackedDQN"]
