"""Networks of appendix F: the MLP (256×2, ReLU) for state observations, the 3-layer MiniGrid CNN,
and a batched critic ensemble so that TD3's twin critics run as one module."""

from __future__ import annotations

import math

import torch
from torch import nn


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

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(obs)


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
                x = torch.relu(x)
        return x.squeeze(-1)

    def q1(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        """The first critic only (TD3's actor objective); shape (B,)."""
        x = torch.cat([obs, act], dim=-1)
        for i, layer in enumerate(self.layers):
            x = torch.addmm(layer.bias[0], x, layer.weight[0])
            if i < len(self.layers) - 1:
                x = torch.relu(x)
        return x.squeeze(-1)


class MiniGridCNN(nn.Module):
    """Appendix F: conv 16 → max-pool → conv 16 → conv 32, kernel 2, ReLU; then a linear Q head.

    Input: the 7×7×3 MiniGrid semantic map (uint8, channels last), scaled by 1/10 (its values are
    small object, colour and state indices).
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

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        x = obs.permute(0, 3, 1, 2).float() * 0.1
        return self.head(self.features(x))


def polyak(source: nn.Module, target: nn.Module, tau: float) -> None:
    """In-place ``θ̂ ← (1 − τ) θ̂ + τ θ`` over all parameters (one fused foreach call)."""
    with torch.no_grad():
        tgt = list(target.parameters())
        torch._foreach_lerp_(tgt, list(source.parameters()), tau)
