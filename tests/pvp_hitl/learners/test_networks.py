"""The fast forward passes of networks.py against their reference modules, in value and in gradient."""

from __future__ import annotations

import copy
import math

import pytest
import torch
from torch import nn

from pvp_hitl.learners.networks import Actor, EnsembleLinear, MiniGridCNN, TwinCritic, mlp


def _grads(out: torch.Tensor, module: nn.Module, weights: torch.Tensor) -> list[torch.Tensor]:
    """d(sum(out * weights)) / d(every parameter of ``module``)."""
    return list(torch.autograd.grad((out * weights).sum(), list(module.parameters()), allow_unused=False))


def _assert_grads_close(got: list[torch.Tensor], want: list[torch.Tensor], names: list[str]) -> None:
    """Equal up to float rounding: 1e-6 absolute, scaled by the gradient's magnitude when it exceeds 1 (the
    byte maps reach ~25 after scaling, and their gradients ~100)."""
    assert len(got) == len(want) == len(names)
    for g, w, name in zip(got, want, names, strict=True):
        atol = 1e-6 * max(1.0, w.abs().max().item())
        torch.testing.assert_close(g, w, atol=atol, rtol=1e-5, msg=lambda m, name=name: f"grad of {name}: {m}")


# -- MiniGridCNN ------------------------------------------------------------------------------------
def _maps(kind: str, shape: tuple[int, int, int], n: int = 12, seed: int = 0) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    h, w, c = shape
    if kind == "uint8":  # any byte
        return torch.randint(0, 256, (n, h, w, c), generator=g, dtype=torch.uint8)
    if kind == "minigrid":  # object / colour / state indices
        return torch.randint(0, 11, (n, h, w, c), generator=g, dtype=torch.uint8)
    if kind == "constant":  # every 2x2 pooling window is a four-way tie
        return torch.randint(0, 11, (n, 1, 1, 1), generator=g, dtype=torch.uint8).expand(n, h, w, c).contiguous()
    if kind == "binary":  # many ties
        return torch.randint(0, 2, (n, h, w, c), generator=g, dtype=torch.uint8)
    if kind == "stripes":  # rows alternate: ties inside each row of a window, none between rows
        rows = (torch.arange(h) % 2).to(torch.uint8).mul_(5).view(1, h, 1, 1)
        return rows.expand(n, h, w, c).contiguous()
    if kind == "zeros":  # conv1 = its bias everywhere: ties, and ReLU zeroing the negative channels
        return torch.zeros(n, h, w, c, dtype=torch.uint8)
    if kind in ("tied-distinct", "partly-tied"):  # see _tie_without_equal_patches
        maps = torch.randint(0, 11, (n, h, w, c), generator=g, dtype=torch.uint8)
        if kind == "tied-distinct":  # the channels other than the last constant per map: four-way ties
            maps[..., :-1] = maps[:, :1, :1, :-1]
        else:  # ... constant along each row: the two elements of a window's row tie, its two rows differ
            maps[..., :-1] = maps[:, :, :1, :-1]
        return maps
    raise AssertionError(kind)


def _tie_without_equal_patches(net: MiniGridCNN) -> None:
    """Zero conv1's weights on the last channel: that channel then never changes a conv1 output, so the
    "tied-distinct" maps tie in every pooling window although the four patches differ (in that channel),
    and which element the max-pool routes the gradient to shows in the gradient of those weights."""
    with torch.no_grad():
        net.features[0].weight[:, -1] = 0.0


def _reference(net: MiniGridCNN, obs: torch.Tensor) -> torch.Tensor:
    return net.head(net.features(obs.permute(0, 3, 1, 2).float() * 0.1))


SHAPES = [(7, 7, 3), (9, 11, 3)]  # the MiniGrid map; a larger, non-square one (several conv3 cells)
MAPS = ["uint8", "minigrid", "constant", "binary", "stripes", "zeros", "tied-distinct", "partly-tied"]


@pytest.mark.parametrize("kind", MAPS)
@pytest.mark.parametrize("shape", SHAPES)
def test_minigrid_cnn_forward_equals_its_reference_stack_in_value_and_gradient(shape, kind):
    torch.manual_seed(1)
    net = MiniGridCNN(7, shape)
    if kind in ("tied-distinct", "partly-tied"):
        _tie_without_equal_patches(net)
    obs = _maps(kind, shape)
    out, ref = net(obs), _reference(net, obs)
    assert out.shape == ref.shape == (len(obs), 7)
    torch.testing.assert_close(out, ref, atol=1e-6, rtol=0)
    weights = torch.randn(out.shape, generator=torch.Generator().manual_seed(2))
    names = [name for name, _ in net.named_parameters()]
    assert len(names) == 8  # three convolutions and the head, weight and bias each
    _assert_grads_close(_grads(out, net, weights), _grads(ref, net, weights), names)


@pytest.mark.parametrize("kind", ["minigrid", "constant"])
def test_minigrid_cnn_encode_equals_the_feature_stack(kind):
    torch.manual_seed(3)
    net = MiniGridCNN(5)
    obs = _maps(kind, (7, 7, 3))
    torch.testing.assert_close(net.encode(obs), net.features(obs.permute(0, 3, 1, 2).float() * 0.1), atol=1e-6,
                               rtol=0)


@pytest.mark.parametrize("kind", ["uint8", "minigrid", "binary"])
def test_minigrid_cnn_no_grad_path_equals_the_grad_path(kind):
    torch.manual_seed(4)
    net = MiniGridCNN(7)
    obs = _maps(kind, (7, 7, 3))
    with_grad = net(obs)
    assert with_grad.requires_grad
    with torch.no_grad():
        without = net(obs)
    assert not without.requires_grad
    assert torch.equal(without, with_grad.detach())
    frozen = copy.deepcopy(net).requires_grad_(False)  # a target network: no grad, outside no_grad()
    assert torch.equal(frozen(obs), without)


def test_minigrid_cnn_copies_use_their_own_parameters():
    """``convs`` caches the conv modules: a deep copy (target network) must use the copied ones."""
    torch.manual_seed(5)
    net = MiniGridCNN(7)
    target = copy.deepcopy(net)
    with torch.no_grad():
        for p in net.parameters():
            p.add_(torch.randn_like(p))
    obs = _maps("minigrid", (7, 7, 3))
    torch.testing.assert_close(target(obs), _reference(target, obs), atol=1e-6, rtol=0)
    torch.testing.assert_close(net(obs), _reference(net, obs), atol=1e-6, rtol=0)
    loaded = MiniGridCNN(7)
    loaded.load_state_dict(net.state_dict())
    assert torch.equal(loaded(obs), net(obs))


# -- Actor ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("hidden", [(256, 256), (8,), (16, 8, 4)])
def test_actor_forward_equals_its_net_sequential(hidden):
    torch.manual_seed(6)
    actor = Actor(11, 3, hidden)
    obs = torch.randn(9, 11) * 3
    out, ref = actor(obs), actor.net(obs)
    assert isinstance(actor.net[-1], nn.Tanh)
    torch.testing.assert_close(out, ref, atol=1e-6, rtol=0)
    assert out.abs().max() <= 1.0
    weights = torch.randn(out.shape)
    names = [name for name, _ in actor.named_parameters()]
    _assert_grads_close(_grads(out, actor, weights), _grads(ref, actor, weights), names)
    obs_copy = obs.clone()
    actor(obs)
    assert torch.equal(obs, obs_copy)  # the input is not modified in place


def test_actor_copies_use_their_own_parameters():
    torch.manual_seed(7)
    actor = Actor(4, 2, (8, 8))
    target = copy.deepcopy(actor)
    with torch.no_grad():
        for p in actor.parameters():
            p.mul_(-2.0)
    obs = torch.randn(5, 4)
    torch.testing.assert_close(target(obs), target.net(obs), atol=1e-6, rtol=0)
    torch.testing.assert_close(actor(obs), actor.net(obs), atol=1e-6, rtol=0)


# -- TwinCritic and EnsembleLinear ----------------------------------------------------------------------
def _member(critic: TwinCritic, i: int) -> nn.Sequential:
    """Critic ``i`` as an independent MLP sharing (views of) the ensemble's weights."""
    sizes = [critic.layers[0].weight.shape[1]] + [layer.weight.shape[2] for layer in critic.layers]
    net = mlp(sizes)
    linears = [m for m in net if isinstance(m, nn.Linear)]
    for lin, layer in zip(linears, critic.layers, strict=True):
        del lin.weight, lin.bias
        lin.weight = layer.weight[i].t()  # non-leaf views: gradients flow to the ensemble's parameters
        lin.bias = layer.bias[i, 0]
    return net


@pytest.mark.parametrize("n, hidden", [(2, (256, 256)), (3, (8, 6))])
def test_twin_critic_forward_equals_n_independent_mlps(n, hidden):
    torch.manual_seed(8)
    critic = TwinCritic(6, 2, n=n, hidden=hidden)
    obs, act = torch.randn(10, 6), torch.rand(10, 2) * 2 - 1
    out = critic(obs, act)
    assert out.shape == (n, 10)
    ref = torch.stack([_member(critic, i)(torch.cat([obs, act], dim=1)).squeeze(-1) for i in range(n)])
    torch.testing.assert_close(out, ref, atol=1e-6, rtol=0)
    weights = torch.randn(out.shape)
    names = [name for name, _ in critic.named_parameters()]
    _assert_grads_close(_grads(out, critic, weights), _grads(ref, critic, weights), names)


def test_twin_critic_takes_one_input_per_member():
    torch.manual_seed(9)
    critic = TwinCritic(4, 2, n=2, hidden=(8, 8))
    obs, act = torch.randn(2, 7, 4), torch.randn(2, 7, 2)
    out = critic(obs, act)
    for i in range(2):
        want = _member(critic, i)(torch.cat([obs[i], act[i]], dim=1)).squeeze(-1)
        torch.testing.assert_close(out[i], want, atol=1e-6, rtol=0)


def test_q1_equals_the_first_row_of_forward_in_value_and_gradient():
    torch.manual_seed(10)
    critic = TwinCritic(5, 3, n=2, hidden=(32, 16))
    obs, act = torch.randn(12, 5), torch.randn(12, 3).requires_grad_()
    q1, full = critic.q1(obs, act), critic(obs, act)
    assert q1.shape == (12,)
    torch.testing.assert_close(q1, full[0], atol=1e-6, rtol=0)
    weights = torch.randn(12)
    params = [act, *critic.parameters()]
    got = torch.autograd.grad((q1 * weights).sum(), params)
    want = torch.autograd.grad((full[0] * weights).sum(), params)
    for g, w in zip(got, want, strict=True):
        torch.testing.assert_close(g, w, atol=1e-6, rtol=1e-5)
    assert not any(g[1:].abs().sum() for g in got[1:])  # nothing flows to the second critic


@pytest.mark.parametrize("n, fan_in, fan_out", [(2, 4, 300), (3, 256, 64)])
def test_ensemble_linear_init_is_uniform_within_nn_linear_bounds(n, fan_in, fan_out):
    torch.manual_seed(11)
    layer = EnsembleLinear(n, fan_in, fan_out)
    assert layer.weight.shape == (n, fan_in, fan_out) and layer.bias.shape == (n, 1, fan_out)
    bound = 1.0 / math.sqrt(fan_in)
    for p in (layer.weight, layer.bias):
        assert p.abs().max() <= bound
        assert p.abs().max() > 0.9 * bound and p.min() < -0.9 * bound  # the whole range, both signs
        assert abs(p.mean().item()) < 0.15 * bound
    assert not torch.equal(layer.weight[0], layer.weight[1])  # independent members
    x = torch.randn(n, 5, fan_in)
    torch.testing.assert_close(layer(x), x @ layer.weight + layer.bias, atol=1e-5, rtol=1e-5)
