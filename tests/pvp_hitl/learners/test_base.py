"""The learner contract's defaults (pvp_hitl.learners.base): when gradient steps start (appendix F), the NaN flag,
and one clipped gradient step."""

from types import SimpleNamespace

import numpy as np
import pytest
import torch

from pvp_hitl.learners.base import Learner, LearnerBase
from pvp_hitl.learners.optim import FlatAdam


def base(gradient_steps=2, learning_starts=50) -> LearnerBase:
    learner = LearnerBase()
    learner.cfg = SimpleNamespace(gradient_steps=gradient_steps, learning_starts=learning_starts)
    learner.nonfinite = torch.zeros((), dtype=torch.bool)
    return learner


def test_updates_start_at_learning_starts_with_gradient_steps_each():
    learner = base()
    assert [learner.updates_at(s) for s in (0, 49, 50, 51)] == [0, 0, 2, 2]
    assert learner.end_of_step() is None and learner.bind(None) is None


def test_the_nan_flag_turns_on_at_the_first_nonfinite_loss_and_stays_on():
    learner = base()
    learner.flag_nonfinite(torch.tensor(1.0), torch.tensor(-3.0))
    assert not learner.nonfinite
    learner.flag_nonfinite(torch.tensor(2.0), torch.tensor(float("inf")))
    assert learner.nonfinite
    learner.flag_nonfinite(torch.tensor(0.0))
    assert learner.nonfinite
    fresh = base()
    fresh.flag_nonfinite(torch.tensor(float("nan")))
    assert fresh.nonfinite


def test_a_gradient_step_clips_the_global_norm_only_when_asked():
    def step(max_grad_norm):
        w = torch.nn.Parameter(torch.tensor([3.0, 4.0]))
        opt = FlatAdam([w], lr=1.0)
        LearnerBase._gradient_step(opt, (w * torch.tensor([30.0, 40.0])).sum(), max_grad_norm=max_grad_norm)
        return opt.grad.clone()

    assert step(None).tolist() == [30.0, 40.0]  # norm 50, unclipped
    assert step(5.0).numpy() == pytest.approx(np.array([3.0, 4.0]), rel=1e-5)  # scaled to norm 5
    assert step(100.0).tolist() == [30.0, 40.0]  # under the limit: left as is


def test_a_learner_is_recognised_by_its_methods():
    class Complete(LearnerBase):
        rng, generator, nonfinite = np.random.default_rng(0), torch.Generator(), torch.zeros(())

        def act(self, obs, *, explore, step): ...
        def update(self, batch): ...
        def q_values(self, batch): ...
        def state_dict(self): ...
        def load_state_dict(self, state): ...
        def weights(self): ...

    assert isinstance(Complete(), Learner)
    assert not isinstance(base(), Learner)  # the defaults alone are no learner
