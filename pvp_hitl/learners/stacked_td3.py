"""K TD3 learners (PVP-TD3, its variants, the TD3 baseline) updated as one stacked computation
(docs/design.md, "The batched engine"; the update is :mod:`pvp_hitl.learners.td3`'s).

The actors are stacked along a leading K axis (one ``baddbmm`` per layer), the twin critics along
2K. Each run keeps its batches, target noise and generator; its proxy rows are laid out as in the
single learner (``[s; s_h; s_h]``, padded at the end to the group's longest), and the objective is the single
learner's own (:func:`~pvp_hitl.learners.objectives.td3_objective`, one value per run). Appended zero rows change
neither a matmul's other rows nor its weight gradient, so each run's update is the single run's,
bit for bit on this CPU (``tests/pvp_hitl/learners/test_stacked_td3.py`` pins it).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch
import torch.nn.functional as F

from pvp_hitl.learners.buffers import Batch
from pvp_hitl.learners.losses import actions_differ, deterministic_actor_loss
from pvp_hitl.learners.objectives import stack_batches, td3_objective
from pvp_hitl.learners.stacked import RunAdam, RunView, Stack, StackedAdam, check_same, polyak_runs, run_linear
from pvp_hitl.learners.td3 import TD3Learner


def _pad(x: torch.Tensor, rows: int) -> torch.Tensor:
    """``x`` with zero rows appended up to ``rows`` rows."""
    return x if len(x) == rows else F.pad(x, (0, 0) * (x.dim() - 1) + (0, rows - len(x)))


class _RunBiasGrad(torch.autograd.Function):
    """The identity on ``y = baddbmm(bias, x, W)`` (2K, M, 1) that gives ``bias`` (2K, 1, 1) its gradient,
    summed over each run's own rows only. A one-output layer's bias gradient is a reduction along
    contiguous memory, whose rounding depends on its length: zero padding would change it."""

    @staticmethod
    def forward(ctx: Any, y: torch.Tensor, bias: torch.Tensor, rows: tuple[int, ...]) -> torch.Tensor:
        ctx.rows = rows
        return y.clone()

    @staticmethod
    def backward(ctx: Any, grad: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, None]:
        parts = [grad[2 * k:2 * k + 2, :m].sum(dim=1, keepdim=True) for k, m in enumerate(ctx.rows)]
        return grad, torch.cat(parts), None


class StackedTD3:
    """The group of ``learners`` (one per run, built as for a single run); :attr:`views` are the runs."""

    def __init__(self, learners: Sequence[TD3Learner]) -> None:
        check_same(learners)
        self.learners, self.k = list(learners), len(learners)
        self.cfg, self.variant = learners[0].cfg, learners[0].variant
        self.actor = Stack([list(x.actor.parameters()) for x in learners])
        self.critic = Stack([list(x.critic.parameters()) for x in learners])
        self.actor_target = Stack([list(x.actor_target.parameters()) for x in learners], grads=False)
        self.critic_target = Stack([list(x.critic_target.parameters()) for x in learners], grads=False)
        self.actor_opt = StackedAdam(self.actor, self.cfg.lr, kernel=self.cfg.adam)
        self.critic_opt = StackedAdam(self.critic, self.cfg.lr, kernel=self.cfg.adam)
        for k, x in enumerate(learners):
            for name, opt in (("actor_opt", self.actor_opt), ("critic_opt", self.critic_opt)):
                view = RunAdam(opt, k)
                view.load_state_dict(getattr(x, name).state_dict())
                setattr(x, name, view)
        self.device = self.actor.flat.device
        self.dtype = torch.bfloat16 if self.cfg.precision == "bf16" else torch.float32
        self.views = [RunView(x) for x in learners]

    # -- stacked networks -------------------------------------------------------------------------
    def _w(self, stack: Stack) -> list[torch.Tensor]:
        """The blocks to compute with: the parameters, or (bf16) one bf16 copy of each for this use,
        so that every weight is cast once per update, not at every product as under autocast."""
        return stack.blocks if self.dtype == torch.float32 else [b.to(self.dtype) for b in stack.blocks]

    def _actor(self, blocks: list[torch.Tensor], x: torch.Tensor) -> torch.Tensor:
        """μ of every run: (K, B, obs) -> (K, B, act), as :class:`~pvp_hitl.learners.networks.Actor`."""
        n, x = len(blocks) // 2, x.to(self.dtype)
        for i in range(n):
            weight, bias = blocks[2 * i], blocks[2 * i + 1]
            x = run_linear(bias.unsqueeze(1), x, weight)
            x = x.relu_() if i < n - 1 else x.tanh_()
        return x

    def _critic(self, blocks: list[torch.Tensor], obs: torch.Tensor, act: torch.Tensor,
                rows: Sequence[int] | None = None) -> torch.Tensor:
        """Both critics of every run: (K, M, ·) -> (K, 2, M), as :class:`~pvp_hitl.learners.networks.TwinCritic`;
        ``rows``: each run's rows before its padding (the last bias's gradient sums over those only)."""
        x = torch.cat([obs.to(self.dtype), act.to(self.dtype)], dim=-1)
        k, m = x.shape[:2]
        x = x.unsqueeze(1).expand(k, 2, m, x.shape[-1]).reshape(2 * k, m, x.shape[-1])
        n = len(blocks) // 2
        for i in range(n):
            weight, bias = blocks[2 * i], blocks[2 * i + 1]
            bias = bias.reshape(2 * k, *bias.shape[2:])
            if i == n - 1 and rows is not None and bias.requires_grad:
                x = _RunBiasGrad.apply(torch.baddbmm(bias.detach(), x, weight.reshape(2 * k, *weight.shape[2:])),
                                       bias, tuple(rows))
            else:
                x = torch.baddbmm(bias, x, weight.reshape(2 * k, *weight.shape[2:]))
            if i < n - 1:
                x = x.relu_()
        return x.squeeze(-1).view(k, 2, m)

    def _q1(self, blocks: list[torch.Tensor], obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        """The first critic of every run: (K, B); a one-output layer as the single run's ``addmm``
        (its matrix-vector kernel rounds differently from the batched one)."""
        x = torch.cat([obs.to(self.dtype), act.to(self.dtype)], dim=-1)
        n = len(blocks) // 2
        for i in range(n):
            weight, bias = blocks[2 * i][:, 0], blocks[2 * i + 1][:, 0]
            if weight.shape[-1] == 1:
                x = torch.stack([torch.addmm(bias[k], x[k], weight[k]) for k in range(self.k)])
            else:
                x = torch.baddbmm(bias, x, weight)
            if i < n - 1:
                x = x.relu_()
        return x.squeeze(-1)

    # -- the update -------------------------------------------------------------------------------
    def _proxy_rows(self, batches: Sequence[Batch | None]) -> tuple[Any, ...]:
        """Each run's critic inputs as the single learner lays them out, padded; the positions of
        Q(s, a_h) and Q(s, a_n), I and d on the intervened rows (padding: 0); each run's row count."""
        v, rows = self.variant, []
        for b in batches:
            if b is None:
                rows.append(None)
                continue
            obs, n_batch = b.obs.flatten(1).float(), len(b)
            human = b.intervene.nonzero().squeeze(1)
            obs_h, a_h, a_n, n = obs[human], b.action_human[human], b.action_novice[human], len(human)
            seq = torch.arange(n)
            if not v.td:
                parts, pos_h, pos_n = [(obs_h, a_h), (obs_h, a_n)], seq, n + seq
            elif torch.equal(b.action[human], a_h):
                parts, pos_h, pos_n = [(obs, b.action), (obs_h, a_n)], human, n_batch + seq
            else:
                parts, pos_h, pos_n = [(obs, b.action), (obs_h, a_h), (obs_h, a_n)], n_batch + seq, n_batch + n + seq
            rows.append((torch.cat([o for o, _ in parts]), torch.cat([a for _, a in parts]), pos_h, pos_n,
                         b.intervene[human], actions_differ(a_h, a_n)))
        ref = next(r for r in rows if r is not None)
        m, n_max = max(len(r[0]) for r in rows if r), max(len(r[2]) for r in rows if r)
        empty = (ref[0][:0], ref[1][:0], ref[2][:0], ref[3][:0], ref[4][:0], ref[5][:0])
        rows = [empty if r is None else r for r in rows]
        out = [torch.stack([_pad(r[0], m) for r in rows]), torch.stack([_pad(r[1], m) for r in rows])]
        out += [torch.stack([_pad(r[j], n_max) for r in rows]) for j in (2, 3, 4, 5)]
        return (*(t.to(self.device) for t in out), [len(r[0]) for r in rows])

    def update(self, batches: Sequence[Batch | None]) -> list[dict[str, torch.Tensor] | None]:
        """One gradient step of every run whose batch is not None (:meth:`TD3Learner.update`, stacked)."""
        cfg, v, runs = self.cfg, self.variant, [k for k, b in enumerate(batches) if b is not None]
        if not runs:
            return [None] * self.k
        b = stack_batches(batches, self.device)
        obs, next_obs = b.obs.flatten(2).float(), b.next_obs.flatten(2).float()
        noise = torch.stack([torch.zeros(batches[runs[0]].action.shape) if x is None else
                             torch.randn(x.action.shape, generator=learner.generator) * cfg.target_policy_noise
                             for x, learner in zip(batches, self.learners, strict=True)]).to(self.device)
        with torch.no_grad():
            clip = cfg.target_noise_clip
            next_action = self._actor(self._w(self.actor_target), next_obs).float() + noise.clamp(-clip, clip)
            next_q = self._critic(self._w(self.critic_target), next_obs, next_action.clamp(-1, 1)).float()
        n_batch, critic = obs.shape[1], self._w(self.critic)
        q_human = q_novice = intervene = differ = None
        if v.proxy is None:
            q_behavior = self._critic(critic, obs, b.action).float()
        else:
            rows, acts, pos_h, pos_n, intervene, differ, lengths = self._proxy_rows(batches)
            q = self._critic(critic, rows, acts, lengths).float()
            q_behavior = q[:, :, :n_batch]
            q_human = q.gather(2, pos_h.unsqueeze(1).expand(self.k, 2, -1))
            q_novice = q.gather(2, pos_n.unsqueeze(1).expand(self.k, 2, -1))
        loss, terms = td3_objective(v, cfg, next_q=next_q, b=b, n_batch=n_batch, q_behavior=q_behavior,
                                    q_human=q_human, q_novice=q_novice, label=intervene, differ=differ)
        self.critic_opt.minimize(loss, runs, cfg.max_grad_norm)
        for k in runs:
            self.learners[k].n_updates += 1
            self.learners[k].flag_nonfinite(loss[k].detach())
        actors = [k for k in runs if self.learners[k].n_updates % cfg.policy_delay == 0]
        actor_loss = None
        if actors:
            action = self._actor(self._w(self.actor), obs)
            actor_loss = deterministic_actor_loss(self._q1(self._w(self.critic), obs, action))
            self.actor_opt.minimize(actor_loss, actors, None, only_self=True)
            polyak_runs(self.critic, self.critic_target, cfg.tau, actors)
            polyak_runs(self.actor, self.actor_target, cfg.tau, actors)
        out: list[dict[str, torch.Tensor] | None] = [None] * self.k
        for k in runs:
            out[k] = {name: t[k].detach() for name, t in terms.items()}
            if actor_loss is not None and k in actors:
                out[k]["actor"] = actor_loss[k].detach()
            out[k]["critic"] = loss[k].detach()
        return out

    def end_of_step(self, runs: Sequence[int]) -> None:
        """TD3 moves its targets inside :meth:`update`; nothing per environment step."""


__all__ = ["StackedTD3"]
