"""StackedDQN (docs/design.md, "The batched engine"): each run of a group is updated bit for bit as its single
DQN learner would be, target networks included, also when a run has no batch yet."""

import pytest

from tests.pvp_hitl.learners.stacking import dqn, run_both, same


@pytest.mark.parametrize("adam", ["fused", "flat"])
@pytest.mark.parametrize("algo", ["pvp", "dqn"])
def test_each_stacked_dqn_run_updates_bit_for_bit_as_its_single_learner(algo, adam):
    skip = lambda k, i: k == 0 and i < 2  # noqa: E731
    singles, group = run_both(lambda s: dqn(algo, s, learning_starts=0, adam=adam), 3, 5, discrete=True, skip=skip)
    for single, view in zip(singles, group.views, strict=True):
        assert same(single.weights(), view.weights())
        assert same(single.state_dict()["q_target"], view.state_dict()["q_target"])
