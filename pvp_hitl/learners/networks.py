"""Networks of appendix F: the MLP (256×2, ReLU) for state observations, the 3-layer MiniGrid CNN,
and a batched critic ensemble so that TD3's twin critics run as one module."""

from __future__ import annotations

import math
from contextlib import nullcontext
from typing import Any

import torch
from torch import nn


def autocast(precision: str, device: torch.device | str = "cpu") -> Any:
    """bf16 autocast of the matrix products for ``learner.precision = "bf16"`` (parameters, optimiser
    and the losses' reductions stay fp32), else nothing."""
    if precision == "bf16":
        return torch.autocast(torch.device(device).type, dtype=torch.bfloat16)
    return nullcontext()


def mlp(sizes: list[int], out_act: type[nn.Module] | None = None) -> nn.Sequential:
    """Linear layers with ReLU between them (and ``out_act`` after the last one, if given)."""
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers.append(nn.ReLU())
    if out_act is not None:
        layers.append(out_act())
    return nn.Sequential(*layers)


class Actor(nn.Module):
    """Deterministic policy ``μ(s) ∈ [-1, 1]^k``: MLP 256×2 with a tanh output."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: tuple[int, ...] = (256, 256)) -> None:
        super().__init__()
        self.net = mlp([obs_dim, *hidden, act_dim], out_act=nn.Tanh)
        self._linears = [m for m in self.net if isinstance(m, nn.Linear)]

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        x = obs  # = self.net(obs), without a module call per layer
        for i, layer in enumerate(self._linears):
            x = torch.addmm(layer.bias, x, layer.weight.t())
            x = x.relu_() if i < len(self._linears) - 1 else x.tanh_()
        return x


class EnsembleLinear(nn.Module):
    """``n`` independent linear layers applied in one batched matmul: (n, B, in) -> (n, B, out)."""

    def __init__(self, n: int, in_features: int, out_features: int) -> None:
        super().__init__()
        self.weight = nn.Parameter(torch.empty(n, in_features, out_features))
        self.bias = nn.Parameter(torch.empty(n, 1, out_features))
        bound = 1.0 / math.sqrt(in_features)  # nn.Linear's default initialisation
        nn.init.uniform_(self.weight, -bound, bound)
        nn.init.uniform_(self.bias, -bound, bound)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.baddbmm(self.bias, x, self.weight)


class TwinCritic(nn.Module):
    """``n`` Q-functions ``Q_i(s, a)`` (MLP 256×2 each) evaluated together; returns (n, B)."""

    def __init__(self, obs_dim: int, act_dim: int, n: int = 2, hidden: tuple[int, ...] = (256, 256)) -> None:
        super().__init__()
        sizes = [obs_dim + act_dim, *hidden, 1]
        self.n = n
        self.layers = nn.ModuleList(EnsembleLinear(n, sizes[i], sizes[i + 1]) for i in range(len(sizes) - 1))

    def forward(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        x = torch.cat([obs, act], dim=-1)
        x = x.unsqueeze(0).expand(self.n, *x.shape) if x.dim() == 2 else x
        for i, layer in enumerate(self.layers):
            x = layer(x)
            if i < len(self.layers) - 1:
                x = x.relu_()  # in place: the matmul's backward does not need its output
        return x.squeeze(-1)

    def q1(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        """The first critic only (TD3's actor objective); shape (B,)."""
        x = torch.cat([obs, act], dim=-1)
        for i, layer in enumerate(self.layers):
            x = torch.addmm(layer.bias[0], x, layer.weight[0])
            if i < len(self.layers) - 1:
                x = x.relu_()
        return x.squeeze(-1)


class MiniGridCNN(nn.Module):
    """Appendix F: conv 16 → max-pool → conv 16 → conv 32, kernel 2, ReLU; then a linear Q head.

    Input: the 7×7×3 MiniGrid semantic map (uint8, channels last), scaled by 1/10 (its values are
    small object, colour and state indices).

    ``features`` (the conv stack, channels first) and ``head`` hold the parameters and are the
    reference; ``forward`` computes the same function as matrix products on the channels-last map,
    which on a CPU is several times faster for maps this small: each 2×2 convolution is one matmul
    over the map's 2×2 patches (gathered with precomputed indices), and the 2×2 max-pool compares
    the four elements of each window, ties going to the first one as in ``nn.MaxPool2d``.
    """

    def __init__(self, n_actions: int, obs_shape: tuple[int, int, int] = (7, 7, 3)) -> None:
        super().__init__()
        h, w, c = obs_shape
        self.features = nn.Sequential(
            nn.Conv2d(c, 16, 2), nn.ReLU(), nn.MaxPool2d(2),
            nn.Conv2d(16, 16, 2), nn.ReLU(),
            nn.Conv2d(16, 32, 2), nn.ReLU(),
            nn.Flatten(),
        )
        with torch.no_grad():
            n_flat = self.features(torch.zeros(1, c, h, w)).shape[1]
        self.head = nn.Linear(n_flat, n_actions)
        self.convs = [self.features[0], self.features[3], self.features[5]]
        # Gather indices of the 2x2 patches, each patch in (dy, dx, channel) order.
        # conv1: only the outputs the max-pool reads, as (window element, pooled cell, patch).
        ph, pw = (h - 1) // 2, (w - 1) // 2
        cells = [(2 * y + dy, 2 * x + dx) for dy in (0, 1) for dx in (0, 1) for y in range(ph) for x in range(pw)]
        self.register_buffer("patches1", _patch_index(cells, w, c), persistent=False)
        cells = [(y, x) for y in range(ph - 1) for x in range(pw - 1)]
        self.register_buffer("patches2", _patch_index(cells, pw, 16), persistent=False)
        cells = [(y, x) for y in range(ph - 2) for x in range(pw - 2)]
        self.register_buffer("patches3", _patch_index(cells, pw - 1, 16), persistent=False)
        self.pooled = ph * pw  # cells after the max-pool (the patch indices and this: the stacked DQN's layout)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.head(self.encode(obs))

    def encode(self, obs: torch.Tensor) -> torch.Tensor:
        """The conv stack's flattened output for a batch of uint8 maps (n, h, w, c): ``features``'s values."""
        n = obs.shape[0]
        x = obs.reshape(n, -1).float() * 0.1  # (n, h*w*c): the map, channels last
        x = _conv2x2(x, self.patches1, self.convs[0], relu=False).view(n, 4, self.pooled, -1)
        x = max_pool_2x2(x).relu_()  # after the pool, on 1/4 of the values: max and ReLU commute (values and gradients)
        x = _conv2x2(x.reshape(n, -1), self.patches2, self.convs[1])
        x = _conv2x2(x.reshape(n, -1), self.patches3, self.convs[2])  # (n, cells, 32)
        return x.transpose(1, 2).reshape(n, -1)  # flattened channels first, as nn.Flatten


def _patch_index(cells: list[tuple[int, int]], width: int, channels: int) -> torch.Tensor | None:
    """Flat indices into a channels-last (·, width, channels) map of the 2×2 patches whose top-left
    corners are ``cells``, each patch in (dy, dx, channel) order; None if that is the map itself."""
    index = torch.tensor([((y + dy) * width + x + dx) * channels + ch
                          for y, x in cells for dy in (0, 1) for dx in (0, 1) for ch in range(channels)])
    return None if torch.equal(index, torch.arange(len(index))) else index


def _conv2x2(x: torch.Tensor, patches: torch.Tensor | None, conv: nn.Conv2d, relu: bool = True) -> torch.Tensor:
    """``conv`` (a 2×2 convolution; then a ReLU) at the patches gathered from the flat map ``x``: (n, cells, out)."""
    p = x if patches is None else x.index_select(1, patches)
    weight = conv.weight.permute(0, 2, 3, 1).reshape(conv.out_channels, -1)  # (out, dy·dx·channel)
    y = torch.addmm(conv.bias, p.reshape(-1, weight.shape[1]), weight.t())  # one row per (sample, cell)
    if relu:
        y = y.relu_()  # in place on the matmul's output (not on a view of it: autograd would copy)
    return y.view(x.shape[0], -1, conv.out_channels)


def max_pool_2x2(x: torch.Tensor) -> torch.Tensor:
    """The 2×2 max-pool of :class:`MiniGridCNN` on (n, 4, cells, channels): :class:`MaxPool2x2` where a gradient
    flows, the values alone otherwise."""
    if x.requires_grad:
        return MaxPool2x2.apply(x)  # (n, cells, channels)
    return torch.maximum(torch.maximum(x[:, 0], x[:, 1]), torch.maximum(x[:, 2], x[:, 3]))


class MaxPool2x2(torch.autograd.Function):
    """Max over the 4 elements of each 2×2 window, given as dim 1 of (n, 4, cells, channels) in
    row-major window order. The gradient goes to the first maximal element, as in ``nn.MaxPool2d``
    (the autograd of ``torch.maximum`` would split it between ties, which these small integer maps
    make common). Masks are float: on CPU that is several times faster than bool masks."""

    @staticmethod
    def forward(ctx, x: torch.Tensor) -> torch.Tensor:
        top, bottom = torch.maximum(x[:, 0], x[:, 1]), torch.maximum(x[:, 2], x[:, 3])
        # 1.0 where the second of a pair is strictly larger (the first one wins ties), else 0.0
        right_top, right_bottom = (x[:, 1] - x[:, 0]).sign_().clamp_(min=0), (x[:, 3] - x[:, 2]).sign_().clamp_(min=0)
        use_bottom = (bottom - top).sign_().clamp_(min=0)
        ctx.save_for_backward(right_top, right_bottom, use_bottom)
        return torch.maximum(top, bottom)

    @staticmethod
    def backward(ctx, grad: torch.Tensor) -> torch.Tensor:
        right_top, right_bottom, use_bottom = ctx.saved_tensors
        g_bottom = grad * use_bottom
        g_top = grad - g_bottom
        g1, g3 = g_top * right_top, g_bottom * right_bottom
        return torch.stack([g_top - g1, g1, g_bottom - g3, g3], dim=1)
