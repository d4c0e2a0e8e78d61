"""The stacked kernels both stacked learners run on (pvp_hitl/learners/stacked.py, docs/design.md, "The batched
engine"): in bf16 they move the weights as in fp32. The bit-for-bit equality with the single learners, which runs
every kernel in fp32, is tests/pvp_hitl/learners/test_stacked_td3.py and test_stacked_dqn.py."""

import pytest
import torch

from pvp_hitl.learners.stacked_dqn import StackedDQN
from pvp_hitl.learners.stacked_td3 import StackedTD3
from tests.pvp_hitl.learners.stacking import batch, dqn, td3


@pytest.mark.parametrize("discrete", [False, True])
def test_a_bf16_update_moves_the_weights_as_the_fp32_update_does(discrete):
    def step(precision):
        make = (lambda s: dqn("pvp", s, learning_starts=0, precision=precision)) if discrete else \
            (lambda s: td3("pvp", s, learning_starts=0, precision=precision))
        learners = [make(s) for s in range(2)]
        before = [x.weights() for x in learners]
        before = [{k: v.clone() for k, v in w.items()} for w in before]
        group = (StackedDQN if discrete else StackedTD3)(learners)
        gen = torch.Generator().manual_seed(3)
        group.update([batch(gen, discrete, True) for _ in range(2)])
        return [torch.cat([(v.weights()[k] - w0[k]).flatten() for k in w0]) for v, w0 in zip(group.views, before,
                                                                                              strict=True)]
    for full, half in zip(step("fp32"), step("bf16"), strict=True):
        assert not torch.equal(full, half)  # the matmuls did run in bf16
        assert torch.nn.functional.cosine_similarity(full, half, dim=0) > 0.9
