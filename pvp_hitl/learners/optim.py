"""Adam and polyak averaging over parameters kept in one flat tensor.

A learner's networks are small (a few hundred thousand parameters in a dozen tensors), so on a CPU
a per-tensor optimiser spends more time in bookkeeping than in arithmetic. :func:`flatten_` moves
the parameters of a network into one contiguous tensor (each parameter becomes a view of it, and
likewise its gradient), after which an Adam step, ``zero_grad`` and a polyak update are each a few
elementwise operations on one tensor.

Two kernels compute Adam's step (``learner.adam``): ``"fused"`` (the default) is torch's fused Adam
kernel (``torch._fused_adam_``, what ``torch.optim.Adam(fused=True)`` runs), one pass over each
parameter tensor, ~3x cheaper than ``"flat"``, :func:`adam_update`'s seven elementwise passes over the
flat tensor (the old default, kept and pinned). The two round differently in the last bit; each is the
same on a slice as on the whole parameter tensor it came from, which the stacked learners rely on.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import torch
from torch import nn

from pvp_hitl.config import ADAMS as ADAM_KERNELS

# Added to v before its square root: this CPU's vectorised sqrt is ~20x slower on zeros and subnormals
# (v is exactly 0 for every weight of a dead ReLU unit), and sqrt(v + 1e-30) differs from sqrt(v) by at
# most 1e-15, far below eps.
TINY = 1e-30


def flatten_(params: Iterable[torch.Tensor], *, grads: bool = True) -> tuple[torch.Tensor, torch.Tensor | None]:
    """Re-home ``params`` (in order) as views of one flat tensor; with ``grads`` also their gradients.

    Returns ``(data, grad)``: the flat parameter values and the flat gradient (zeros; None without
    ``grads``). Autograd then accumulates into the gradient views in place, so the gradient must be
    cleared with ``grad.zero_()``, never by setting a parameter's ``.grad`` to None. Values are unchanged.
    """
    params = list(params)
    if not params:
        raise ValueError("flatten_: no parameters")
    if len({p.dtype for p in params}) != 1:
        raise ValueError(f"flatten_: parameters of mixed dtypes {sorted({str(p.dtype) for p in params})}")
    sizes = [p.numel() for p in params]
    data = torch.empty(sum(sizes), dtype=params[0].dtype, device=params[0].device)
    grad = torch.zeros_like(data) if grads else None
    offset = 0
    for p, n in zip(params, sizes, strict=True):
        data[offset:offset + n].copy_(p.detach().reshape(-1))
        p.data = data[offset:offset + n].view_as(p)
        if grad is not None:
            p.grad = grad[offset:offset + n].view_as(p)
        offset += n
    return data, grad


@torch.no_grad()
def adam_update(params: torch.Tensor, grad: torch.Tensor, m: torch.Tensor, v: torch.Tensor, denom: torch.Tensor,
                t: int, lr: float, betas: tuple[float, float], eps: float) -> None:
    """Adam's step number ``t`` on ``params`` in place (:class:`FlatAdam`'s update; ``denom`` is scratch space).
    Elementwise, so applying it to slices of the tensors gives the same values as applying it to all."""
    b1, b2 = betas
    m.lerp_(grad, 1.0 - b1)
    v.mul_(b2).addcmul_(grad, grad, value=1.0 - b2)
    torch.add(v, TINY, out=denom).sqrt_().div_(math.sqrt(1.0 - b2 ** t)).add_(eps)
    params.addcdiv_(m, denom, value=-lr / (1.0 - b1 ** t))




@torch.no_grad()
def fused_adam_update(params: list[torch.Tensor], grads: list[torch.Tensor], m: list[torch.Tensor],
                      v: list[torch.Tensor], steps: list[torch.Tensor], lr: float, betas: tuple[float, float],
                      eps: float) -> None:
    """Adam's step on each tensor of ``params`` in place by torch's fused kernel; ``steps[i]`` (a float
    tensor) is tensor i's step number t, already counted. The kernel's result for an element depends on
    its index in its own tensor (a vectorised body, then a scalar tail), so a parameter must be passed
    as the same tensor (or a slice of the same length) to get the same values."""
    torch._fused_adam_(params, grads, m, v, [], steps, lr=lr, beta1=betas[0], beta2=betas[1], weight_decay=0.0,
                       eps=eps, amsgrad=False, maximize=False)


class FlatAdam:
    """Adam (Kingma & Ba, 2015, Algorithm 1), the update of ``torch.optim.Adam`` without weight decay::

        m ← β1·m + (1 − β1)·g        v ← β2·v + (1 − β2)·g²
        θ ← θ − lr / (1 − β1^t) · m / (√v / √(1 − β2^t) + eps)

    Args:
        params: the parameters to optimise; they are re-homed into one flat tensor (:func:`flatten_`),
            available as :attr:`params` (values) and :attr:`grad` (gradients).
        lr, betas, eps: as in ``torch.optim.Adam``.
        kernel: ``"fused"`` (torch's fused kernel, per parameter tensor) or ``"flat"`` (:func:`adam_update`
            on the flat tensor). Moments are kept flat either way: the state dicts are the same.
    """

    def __init__(self, params: Iterable[torch.Tensor], lr: float, betas: tuple[float, float] = (0.9, 0.999),
                 eps: float = 1e-8, kernel: str = "fused") -> None:
        if kernel not in ADAM_KERNELS:
            raise ValueError(f"Adam: kernel must be one of {', '.join(ADAM_KERNELS)}, got {kernel!r}")
        params = list(params)
        if not lr > 0.0:
            raise ValueError(f"Adam: lr must be > 0, got {lr!r}")
        if not all(0.0 <= b < 1.0 for b in betas):
            raise ValueError(f"Adam: betas must be in [0, 1), got {betas!r}")
        self.params, self.grad = flatten_(params)
        self.lr, self.betas, self.eps = float(lr), (float(betas[0]), float(betas[1])), float(eps)
        self.m, self.v = torch.zeros_like(self.params), torch.zeros_like(self.params)
        self.t = 0
        self.kernel = kernel
        self._denom = torch.empty_like(self.params) if kernel == "flat" else None
        sizes = [p.numel() for p in params]
        self._pieces = [t.split(sizes) for t in (self.params, self.grad, self.m, self.v)]
        self._step = torch.zeros((), dtype=torch.float32, device=self.params.device)

    def zero_grad(self) -> None:
        self.grad.zero_()

    @torch.no_grad()
    def step(self) -> None:
        self.t += 1
        if self.kernel == "flat":
            adam_update(self.params, self.grad, self.m, self.v, self._denom, self.t, self.lr, self.betas, self.eps)
            return
        self._step.fill_(self.t)
        params, grads, m, v = self._pieces
        fused_adam_update(list(params), list(grads), list(m), list(v), [self._step] * len(params), self.lr,
                          self.betas, self.eps)

    def state_dict(self) -> dict:
        return {"t": self.t, "m": self.m.clone(), "v": self.v.clone(), "lr": self.lr, "betas": list(self.betas),
                "eps": self.eps}

    def load_state_dict(self, state: dict) -> None:
        for key in ("m", "v"):
            if tuple(state[key].shape) != tuple(self.params.shape):
                raise ValueError(f"Adam state {key!r} holds {tuple(state[key].shape)} values, the parameters "
                                 f"{tuple(self.params.shape)}")
        self.m.copy_(state["m"])
        self.v.copy_(state["v"])
        self.t = int(state["t"])
        self.lr, self.betas, self.eps = float(state["lr"]), (float(state["betas"][0]), float(state["betas"][1])), \
            float(state["eps"])


def flat_target(source: FlatAdam, target: nn.Module) -> torch.Tensor:
    """Flatten a target network (same architecture as the optimised one) for :func:`polyak`."""
    data, _ = flatten_(target.parameters(), grads=False)
    if data.shape != source.params.shape:
        raise ValueError(f"target network has {data.numel()} parameters, the source {source.params.numel()}")
    return data


@torch.no_grad()
def polyak(source: torch.Tensor | nn.Module, target: torch.Tensor | nn.Module, tau: float) -> None:
    """In place ``θ̂ ← (1 − τ)·θ̂ + τ·θ``: one op on flat tensors, one foreach call on modules."""
    if isinstance(source, torch.Tensor) and isinstance(target, torch.Tensor):
        target.lerp_(source, tau)
    else:
        torch._foreach_lerp_(list(target.parameters()), list(source.parameters()), tau)
