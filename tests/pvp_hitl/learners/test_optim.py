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


@pytest.mark.parametrize("kernel", ["flat", "fused"])
def test_flat_adam_takes_the_steps_of_torch_adam(kernel):
    ours, ref = net(), net()
    opt = FlatAdam(ours.parameters(), lr=1e-2, kernel=kernel)
    ref_opt = torch.optim.Adam(ref.parameters(), lr=1e-2, foreach=False)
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


def test_the_fused_kernel_is_torch_fused_adam_bit_for_bit():
    ours, ref = net(), net()
    opt, ref_opt = FlatAdam(ours.parameters(), lr=1e-2), torch.optim.Adam(ref.parameters(), lr=1e-2, fused=True)
    assert opt.kernel == "fused"  # the default
    for step in range(20):
        for model, o in ((ours, opt), (ref, ref_opt)):
            o.zero_grad()
            loss_of(model, step).backward()
            o.step()
    for p, q in zip(ours.parameters(), ref.parameters(), strict=True):
        assert torch.equal(p, q)
    assert torch.equal(opt.m[-3:], ref_opt.state[ref[2].bias]["exp_avg"])  # the moments too


def test_the_two_kernels_round_differently_and_share_one_state_format():
    models = {k: net() for k in ("flat", "fused")}
    opts = {k: FlatAdam(m.parameters(), lr=1e-2, kernel=k) for k, m in models.items()}
    for step in range(20):
        for k in opts:
            opts[k].zero_grad()
            loss_of(models[k], step).backward()
            opts[k].step()
    assert not torch.equal(opts["flat"].params, opts["fused"].params)  # the old path is a different kernel
    torch.testing.assert_close(opts["flat"].params, opts["fused"].params, rtol=0, atol=1e-6)
    other = FlatAdam(net().parameters(), lr=1e-2, kernel="flat")
    other.load_state_dict(opts["fused"].state_dict())  # a checkpoint of either loads into the other
    assert other.t == 20 and torch.equal(other.m, opts["fused"].m)


@pytest.mark.parametrize("kernel", ["flat", "fused"])
def test_flat_adam_state_round_trip_continues_identically(kernel):
    a, b = net(), net()
    opt_a, opt_b = FlatAdam(a.parameters(), lr=1e-2, kernel=kernel), FlatAdam(b.parameters(), lr=1e-2, kernel=kernel)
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
    with pytest.raises(ValueError, match="'foreach'"):
        FlatAdam(net().parameters(), lr=1e-3, kernel="foreach")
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
