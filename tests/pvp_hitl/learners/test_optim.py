import copy

import pytest
import torch
from torch import nn

from pvp_hitl.learners.optim import FlatAdam, flat_target, flatten_, polyak


def net(seed=0):
    torch.manual_seed(seed)
    return nn.Sequential(nn.Linear(5, 8), nn.ReLU(), nn.Linear(8, 3))


def loss_of(model, seed):
    g = torch.Generator().manual_seed(seed)
    x, y = torch.randn(16, 5, generator=g), torch.randn(16, 3, generator=g)
    return (model(x) - y).pow(2).mean()


def test_flatten_keeps_values_and_makes_parameters_views_of_one_tensor():
    model = net()
    before = [p.detach().clone() for p in model.parameters()]
    data, grad = flatten_(model.parameters())
    assert data.numel() == sum(p.numel() for p in before)
    for p, b in zip(model.parameters(), before, strict=True):
        assert torch.equal(p, b) and p.untyped_storage().data_ptr() == data.untyped_storage().data_ptr()
    loss_of(model, 0).backward()
    assert grad.abs().sum() > 0  # autograd accumulated into the flat gradient
    data.zero_()
    assert all(torch.count_nonzero(p) == 0 for p in model.parameters())


def test_flat_adam_takes_the_steps_of_torch_adam():
    ours, ref = net(), net()
    opt, ref_opt = FlatAdam(ours.parameters(), lr=1e-2), torch.optim.Adam(ref.parameters(), lr=1e-2, foreach=False)
    for step in range(20):
        opt.zero_grad()
        loss_of(ours, step).backward()
        opt.step()
        ref_opt.zero_grad()
        loss_of(ref, step).backward()
        ref_opt.step()
    for p, q in zip(ours.parameters(), ref.parameters(), strict=True):
        torch.testing.assert_close(p, q, rtol=0, atol=1e-6)
    assert not torch.equal(ours[0].weight, net()[0].weight)


def test_flat_adam_state_round_trip_continues_identically():
    a, b = net(), net()
    opt_a, opt_b = FlatAdam(a.parameters(), lr=1e-2), FlatAdam(b.parameters(), lr=1e-2)
    for step in range(5):
        opt_a.zero_grad()
        loss_of(a, step).backward()
        opt_a.step()
    b.load_state_dict(a.state_dict())
    opt_b.load_state_dict(copy.deepcopy(opt_a.state_dict()))
    for step in range(5, 10):
        for model, opt in ((a, opt_a), (b, opt_b)):
            opt.zero_grad()
            loss_of(model, step).backward()
            opt.step()
    assert torch.equal(opt_a.params, opt_b.params)


def test_flat_adam_rejects_bad_settings_and_mismatched_state():
    with pytest.raises(ValueError, match="lr"):
        FlatAdam(net().parameters(), lr=0.0)
    with pytest.raises(ValueError, match="betas"):
        FlatAdam(net().parameters(), lr=1e-3, betas=(0.9, 1.0))
    opt = FlatAdam(net().parameters(), lr=1e-3)
    small = FlatAdam(nn.Linear(2, 2).parameters(), lr=1e-3)
    with pytest.raises(ValueError, match="holds"):
        opt.load_state_dict(small.state_dict())


def test_polyak_on_flat_tensors_equals_the_per_parameter_update():
    src, tgt = net(0), net(1)
    ref = copy.deepcopy(tgt)
    opt = FlatAdam(src.parameters(), lr=1e-3)
    flat = flat_target(opt, tgt)
    polyak(opt.params, flat, 0.005)
    polyak(src, ref, 0.005)
    for p, q in zip(tgt.parameters(), ref.parameters(), strict=True):
        torch.testing.assert_close(p, q, rtol=0, atol=1e-7)
