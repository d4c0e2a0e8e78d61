"""K runs' networks as one stacked computation (docs/design.md, "The batched engine").

:class:`Stack` holds the same parameters of K learners (one per run) as (K, …) blocks of one flat
tensor, and re-homes each learner's parameters as views of its slice, so the single learner still
acts, evaluates and saves its weights as before while the group trains all K at once.
:class:`StackedAdam` is :class:`~pvp_hitl.learners.optim.FlatAdam` over the stack with a step count
per run: a step over all runs at one count is FlatAdam's step on the whole flat tensor, otherwise it
runs per run on that run's slices (elementwise ops: the same values). :class:`RunAdam` shows one
run's share in FlatAdam's ``state_dict`` format, so a grouped run's checkpoint is a single run's.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import torch
from torch import nn

from pvp_hitl.learners.optim import ADAM_KERNELS, TINY, adam_update, flatten_, fused_adam_update


class Stack:
    """The parameters ``per_run[k]`` (same shapes for every k) of K runs as (K, *shape) blocks.

    Args:
        per_run: for each run, its parameter tensors in the single learner's order.
        grads: give the blocks gradients (trainable networks; targets need none).

    After construction ``per_run[k][i]`` is a view of ``blocks[i][k]`` (values unchanged).
    """

    def __init__(self, per_run: Sequence[Sequence[torch.Tensor]], *, grads: bool = True) -> None:
        self.k = len(per_run)
        first = per_run[0]
        blocks = [torch.empty(self.k, *p.shape, dtype=p.dtype, device=p.device) for p in first]
        if grads:
            blocks = [nn.Parameter(b) for b in blocks]
        self.flat, self.grad = flatten_(blocks, grads=grads)
        self.blocks = blocks
        self.sizes = [p.numel() for p in first]
        self.offsets = [sum(self.k * n for n in self.sizes[:i]) for i in range(len(self.sizes))]
        with torch.no_grad():
            for k, params in enumerate(per_run):
                if [tuple(p.shape) for p in params] != [tuple(p.shape) for p in first]:
                    raise ValueError("Stack: the runs' networks differ in shape")
                for block, p in zip(blocks, params, strict=True):
                    block[k].copy_(p)
                    p.data = block.data[k]

    def slices(self, tensor: torch.Tensor, k: int) -> list[torch.Tensor]:
        """Run ``k``'s pieces of a flat tensor laid out as :attr:`flat` (parameters, moments, gradient)."""
        return [tensor[o + k * n:o + (k + 1) * n] for o, n in zip(self.offsets, self.sizes, strict=True)]

    def run_flat(self, tensor: torch.Tensor, k: int) -> torch.Tensor:
        """Run ``k``'s share of ``tensor`` as the single learner's flat tensor (a copy)."""
        return torch.cat(self.slices(tensor, k))

    def set_run_flat(self, tensor: torch.Tensor, k: int, values: torch.Tensor) -> None:
        """Write the single learner's flat ``values`` into run ``k``'s share of ``tensor``."""
        if values.numel() != sum(self.sizes):
            raise ValueError(f"run state holds {values.numel()} values, the network {sum(self.sizes)}")
        with torch.no_grad():
            for piece, part in zip(self.slices(tensor, k), values.to(tensor.device).split(self.sizes), strict=True):
                piece.copy_(part)


class _RunLinear(torch.autograd.Function):
    """``baddbmm(bias, x, weightᵀ)`` for (K, N, in) inputs and (K, out, in) weights, whose weight gradient
    is taken per run as the single learner's ``addmm`` takes it: ``gradᵀ @ x``, one ``mm`` per run with
    the single run's shapes and orientation. The batched kernel computes ``(xᵀ @ grad)ᵀ`` instead, and
    that rounds differently on some CPUs: on the CNN's long reductions (N = batch × cells ≥ 1024), and on
    an AMD EPYC (Zen 4) even for a 6-input actor layer over 40 rows (docs/design.md, "Bit for bit")."""

    @staticmethod
    def forward(ctx: Any, bias: torch.Tensor, x: torch.Tensor, weight: torch.Tensor) -> torch.Tensor:
        ctx.save_for_backward(x, weight)
        return torch.baddbmm(bias, x, weight.transpose(1, 2))

    @staticmethod
    def backward(ctx: Any, grad: torch.Tensor) -> tuple[torch.Tensor | None, ...]:
        x, weight = ctx.saved_tensors
        need_bias, need_x, need_weight = ctx.needs_input_grad
        x, weight = x.to(grad.dtype), weight.to(grad.dtype)  # bf16 autocast: the backward's products in bf16 too
        grad_bias = grad.sum(dim=1, keepdim=True) if need_bias else None
        grad_x = torch.bmm(grad, weight) if need_x else None
        grad_weight = torch.stack([g.t().mm(xk) for g, xk in zip(grad, x, strict=True)]) if need_weight else None
        return grad_bias, grad_x, grad_weight


def run_linear(bias: torch.Tensor, x: torch.Tensor, weight: torch.Tensor) -> torch.Tensor:
    """Every run's ``nn.Linear``: (K, N, in) inputs, (K, out, in) weights, (K, 1, out) biases -> (K, N, out),
    with each run's gradients computed by the single learner's kernels (:class:`_RunLinear`)."""
    return _RunLinear.apply(bias, x, weight)


def _uniform(runs: Sequence[int], counts: Sequence[int], k: int) -> bool:
    return len(runs) == k and len(set(counts)) == 1


class StackedAdam:
    """Adam over a :class:`Stack` with a step count per run (paper appendix F: lr, betas (0.9, 0.999))."""

    def __init__(self, stack: Stack, lr: float, betas: tuple[float, float] = (0.9, 0.999), eps: float = 1e-8,
                 kernel: str = "fused") -> None:
        if kernel not in ADAM_KERNELS:
            raise ValueError(f"Adam: kernel must be one of {', '.join(ADAM_KERNELS)}, got {kernel!r}")
        self.kernel = kernel
        self.stack, self.params, self.grad = stack, stack.flat, stack.grad
        self.lr, self.betas, self.eps = float(lr), (float(betas[0]), float(betas[1])), float(eps)
        self.m, self.v = torch.zeros_like(self.params), torch.zeros_like(self.params)
        self._denom = torch.empty_like(self.params)
        self.t = [0] * stack.k

    def zero_grad(self) -> None:
        self.grad.zero_()

    def minimize(self, loss: torch.Tensor, runs: Sequence[int], max_grad_norm: float | None, *,
                 only_self: bool = False) -> None:
        """One gradient step of the runs ``runs`` on their losses ``loss`` (K,): backward of their sum (into
        this stack's blocks alone if ``only_self``), each run's gradient clipped to ``max_grad_norm`` (None: no
        clipping), then :meth:`step`."""
        self.zero_grad()
        total = loss.sum() if len(runs) == self.stack.k else loss[list(runs)].sum()
        total.backward(inputs=self.stack.blocks if only_self else None)
        if max_grad_norm is not None:
            self.clip(runs, max_grad_norm)
        self.step(runs)

    @torch.no_grad()
    def clip(self, runs: Sequence[int], max_norm: float) -> None:
        """Clip each run's gradient to global norm ``max_norm`` (as ``LearnerBase._gradient_step``)."""
        for k in runs:
            norm = self.stack.run_flat(self.grad, k).norm()
            factor = (max_norm / (norm + 1e-6)).clamp(max=1.0)
            for piece in self.stack.slices(self.grad, k):
                piece.mul_(factor)

    @torch.no_grad()
    def step(self, runs: Sequence[int]) -> None:
        """One Adam step of the runs ``runs``; the others keep their parameters and moments."""
        if self.kernel == "fused":  # each run's slice of each parameter: the single learner's tensors
            st, tensors = self.stack, (self.params, self.grad, self.m, self.v)
            pieces = [[x for k in runs for x in st.slices(t, k)] for t in tensors]
            counts = [torch.full((), float(self.t[k] + 1), device=self.params.device) for k in runs]
            steps = [c for c in counts for _ in st.sizes]
            fused_adam_update(*pieces, steps, self.lr, self.betas, self.eps)
        elif _uniform(runs, self.t, self.stack.k):
            adam_update(self.params, self.grad, self.m, self.v, self._denom, self.t[0] + 1, self.lr, self.betas,
                        self.eps)
        else:
            self._step_per_run(runs)
        for k in runs:
            self.t[k] += 1

    def _step_per_run(self, runs: Sequence[int]) -> None:
        """:func:`adam_update` with each run's own step count: its two scalars as (K, 1) tensors on each
        block, ``addcdiv`` as its kernel's ``value · m / denom`` (the same roundings)."""
        st, (b1, b2) = self.stack, self.betas
        idle = [k for k in range(st.k) if k not in runs]
        saved = [(k, [x.clone() for t in (self.params, self.m, self.v) for x in st.slices(t, k)]) for k in idle]
        t = [self.t[k] + 1 if k not in idle else 1 for k in range(st.k)]
        dev, dtype = self.params.device, self.params.dtype
        root = torch.tensor([[math.sqrt(1.0 - b2 ** n)] for n in t], dtype=dtype, device=dev)
        step = torch.tensor([[-self.lr / (1.0 - b1 ** n)] for n in t], dtype=dtype, device=dev)
        self.m.lerp_(self.grad, 1.0 - b1)
        self.v.mul_(b2).addcmul_(self.grad, self.grad, value=1.0 - b2)
        torch.add(self.v, TINY, out=self._denom).sqrt_()
        for o, n in zip(st.offsets, st.sizes, strict=True):
            self._denom[o:o + st.k * n].view(st.k, n).div_(root)
        self._denom.add_(self.eps)
        scaled = torch.empty_like(self.m)
        for o, n in zip(st.offsets, st.sizes, strict=True):
            torch.mul(self.m[o:o + st.k * n].view(st.k, n), step, out=scaled[o:o + st.k * n].view(st.k, n))
        self.params.add_(scaled.div_(self._denom))
        for k, parts in saved:
            pieces = [x for t in (self.params, self.m, self.v) for x in st.slices(t, k)]
            for piece, old in zip(pieces, parts, strict=True):
                piece.copy_(old)


class RunAdam:
    """Run ``k``'s share of a :class:`StackedAdam`, with :class:`FlatAdam`'s ``state_dict`` format."""

    def __init__(self, adam: StackedAdam, k: int) -> None:
        self.adam, self.k = adam, k

    def state_dict(self) -> dict[str, Any]:
        a, k = self.adam, self.k
        return {"t": a.t[k], "m": a.stack.run_flat(a.m, k), "v": a.stack.run_flat(a.v, k), "lr": a.lr,
                "betas": list(a.betas), "eps": a.eps}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        a, k = self.adam, self.k
        a.stack.set_run_flat(a.m, k, state["m"])
        a.stack.set_run_flat(a.v, k, state["v"])
        a.t[k] = int(state["t"])
        lr, betas, eps = float(state["lr"]), (float(state["betas"][0]), float(state["betas"][1])), float(state["eps"])
        if (lr, betas, eps) != (a.lr, a.betas, a.eps):
            raise ValueError(f"a grouped run's optimiser must match its group's (lr {lr} != {a.lr} or betas/eps)")


@torch.no_grad()
def polyak_runs(source: Stack, target: Stack, tau: float, runs: Sequence[int]) -> None:
    """``θ̂ ← (1 − τ)·θ̂ + τ·θ`` for the runs ``runs`` (all at once when that is every run)."""
    if len(runs) == source.k:
        target.flat.lerp_(source.flat, tau)
        return
    for k in runs:
        for t, s in zip(target.slices(target.flat, k), source.slices(source.flat, k), strict=True):
            t.lerp_(s, tau)


def cloned(state: Any) -> Any:
    """``state`` with every tensor cloned (views of a stack would save the whole stack's storage)."""
    if isinstance(state, torch.Tensor):
        return state.clone()
    if isinstance(state, dict):
        out = type(state)((k, cloned(v)) for k, v in state.items())
        if hasattr(state, "_metadata"):  # nn.Module.state_dict's version info
            out._metadata = state._metadata
        return out
    if isinstance(state, list):
        return [cloned(v) for v in state]
    return state


class RunView:
    """One run of a stacked group as a :class:`~pvp_hitl.learners.base.Learner`: its own single learner,
    whose networks live in the group's stacks. It acts, evaluates, saves and loads exactly as the single
    learner (``state_dict`` in its format, cloned out of the stacks); its updates are the group's."""

    def __init__(self, learner: Any) -> None:
        self.learner = learner

    @property
    def rng(self) -> Any:
        return self.learner.rng

    @property
    def generator(self) -> torch.Generator:
        return self.learner.generator

    @property
    def nonfinite(self) -> torch.Tensor:
        return self.learner.nonfinite

    def act(self, obs: Any, *, explore: bool, step: int) -> Any:
        return self.learner.act(obs, explore=explore, step=step)

    def updates_at(self, step: int) -> int:
        return self.learner.updates_at(step)

    def bind(self, sampler: Any) -> None:
        self.learner.bind(sampler)

    def update(self, batch: Any) -> dict[str, torch.Tensor]:
        raise RuntimeError("a grouped run is updated by its group (pvp_hitl.run.batched)")

    def end_of_step(self) -> None:
        raise RuntimeError("a grouped run is updated by its group (pvp_hitl.run.batched)")

    def q_values(self, batch: Any) -> tuple[float, float]:
        return self.learner.q_values(batch)

    def state_dict(self) -> dict[str, Any]:
        return cloned(self.learner.state_dict())

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.learner.load_state_dict(state)

    def weights(self) -> dict[str, torch.Tensor]:
        return cloned(self.learner.weights())


def check_same(learners: Sequence[Any]) -> None:
    """Refuse a group whose learners differ in hyper-parameters or algorithm (their shapes and schedules)."""
    first = learners[0]
    if first.variant.released:
        raise ValueError("pvp-released is not batched: train its runs one per process (batch = 1)")
    for other in learners[1:]:
        if other.cfg != first.cfg or other.variant != first.variant or type(other) is not type(first):
            raise ValueError("a group's runs must share the learner configuration and algorithm")
