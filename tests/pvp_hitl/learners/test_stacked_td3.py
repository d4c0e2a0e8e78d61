"""StackedTD3 (docs/design.md, "The batched engine"): each run of a group is updated bit for bit as its single
TD3 learner would be, a run without a batch keeps its state, and a run's state moves between the group and a
single learner."""

import pytest
import torch

from tests.pvp_hitl.learners.stacking import run_both, same, td3


@pytest.mark.parametrize("adam", ["fused", "flat"])
@pytest.mark.parametrize("algo", ["pvp", "td3", "pvp-no-td", "pvp-cql"])
def test_each_stacked_td3_run_updates_bit_for_bit_as_its_single_learner(algo, adam):
    singles, group = run_both(lambda s: td3(algo, s, learning_starts=0, adam=adam), 3, 7, equal_human=algo == "pvp")
    for single, view in zip(singles, group.views, strict=True):
        assert same(single.weights(), view.weights())
        state, mine = single.state_dict(), view.state_dict()
        for name in ("actor_opt", "critic_opt"):
            assert state[name]["t"] == mine[name]["t"]
            assert torch.equal(state[name]["m"], mine[name]["m"]) and torch.equal(state[name]["v"], mine[name]["v"])
        assert same(state["actor_target"], mine["actor_target"])
        assert same(state["critic_target"], mine["critic_target"])
        assert torch.equal(single.generator.get_state(), view.generator.get_state())


@pytest.mark.parametrize("adam", ["fused", "flat"])
def test_a_run_without_a_batch_keeps_its_state_while_its_group_updates(adam):
    skip = lambda k, i: k == 1 and i < 3  # noqa: E731 - run 1 starts three updates late
    singles, group = run_both(lambda s: td3("pvp", s, learning_starts=0, max_grad_norm=0.5, adam=adam), 3, 6,
                               skip=skip)
    for single, view in zip(singles, group.views, strict=True):
        assert same(single.weights(), view.weights())
        assert single.n_updates == view.learner.n_updates


def test_a_grouped_runs_state_loads_into_a_single_learner_and_back():
    _, group = run_both(lambda s: td3("pvp", s, learning_starts=0), 2, 3)
    state = group.views[1].state_dict()
    assert all(t.untyped_storage().nbytes() == t.numel() * t.element_size()
               for t in state["actor"].values())  # cloned out of the stack, not views of it
    single = td3("pvp", 7, learning_starts=0)
    single.load_state_dict(state)
    assert same(single.weights(), group.views[1].weights())
    other = td3("pvp", 9, learning_starts=0)
    group.views[0].load_state_dict(other.state_dict())
    assert same(group.views[0].weights(), other.weights())
    assert same(group.views[1].weights(), single.weights())  # its neighbour in the stack is untouched
