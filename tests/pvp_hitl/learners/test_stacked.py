"""The stacked learners of the batched engine (docs/design.md, "The batched engine"): each run of a
group is updated exactly as its single learner would be, and saves in the single learner's format."""

import pytest
import torch

from pvp_hitl.config import LearnerConfig
from pvp_hitl.learners.buffers import Batch
from pvp_hitl.learners.dqn import DQNLearner
from pvp_hitl.learners.stacked_dqn import StackedDQN
from pvp_hitl.learners.stacked_td3 import StackedTD3
from pvp_hitl.learners.td3 import TD3Learner
from pvp_hitl.learners.variants import resolve_learner_config, variant

OBS, ACT, B = 6, 2, 40  # every run's critic batch has ≥ 16 rows (docs/design.md, "The batched engine")


def _td3(algo, seed, **cfg):  # fp32 unless asked: bit for bit is promised in fp32 ("auto" may be bf16 here)
    v = variant(algo, discrete=False)
    c = resolve_learner_config(LearnerConfig(hidden=[32, 32], **{"precision": "fp32", **cfg}), v)
    return TD3Learner(OBS, ACT, c, v, seed)


def _dqn(algo, seed, **cfg):
    v = variant(algo, discrete=True)
    c = resolve_learner_config(LearnerConfig(**{"precision": "fp32", **cfg}), v)
    return DQNLearner((7, 7, 3), 3, c, v, seed, 1000)


def _batch(gen, discrete=False, equal_human=False):
    intervene = (torch.rand(B, generator=gen) < 0.4).float()
    if discrete:
        obs = torch.randint(0, 11, (B, 7, 7, 3), generator=gen, dtype=torch.uint8)
        nxt = torch.randint(0, 11, (B, 7, 7, 3), generator=gen, dtype=torch.uint8)
        a_n, a_h = torch.randint(0, 3, (B,), generator=gen), torch.randint(0, 3, (B,), generator=gen)
        action = torch.where(intervene.bool(), a_h, a_n)
    else:
        obs, nxt = torch.randn(B, OBS, generator=gen), torch.randn(B, OBS, generator=gen)
        a_n, a_h = torch.rand(B, ACT, generator=gen) * 2 - 1, torch.rand(B, ACT, generator=gen) * 2 - 1
        a_h[::3] = a_n[::3]  # some intervened rows whose human action equals the novice's
        action = torch.where(intervene.bool()[:, None], a_h, a_n) if equal_human else torch.rand(B, ACT, generator=gen)
    return Batch(obs=obs, next_obs=nxt, action_novice=a_n, action_human=a_h, action=action,
                 reward=torch.randn(B, generator=gen), done=(torch.rand(B, generator=gen) < 0.1).float(),
                 intervene=intervene, takeover_start=(torch.rand(B, generator=gen) < 0.2).float() * intervene)


def _same(a, b):
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def _run_both(make, n_runs, n_updates, discrete=False, equal_human=False, skip=None):
    """Single learners and a stacked group of the same seeds on the same batches; ``skip(k, i)``: run k
    has no batch at update i (its buffers are still too small)."""
    singles = [make(seed) for seed in range(n_runs)]
    group_learners = [make(seed) for seed in range(n_runs)]
    group = (StackedDQN if discrete else StackedTD3)(group_learners)
    gens = [torch.Generator().manual_seed(100 + k) for k in range(n_runs)]
    for i in range(n_updates):
        batches = [None if skip and skip(k, i) else _batch(gens[k], discrete, equal_human) for k in range(n_runs)]
        for k, b in enumerate(batches):
            if b is not None:
                singles[k].update(b)
        group.update(batches)
        if discrete:
            for k, b in enumerate(batches):
                if b is not None:
                    singles[k].end_of_step()
            group.end_of_step([k for k, b in enumerate(batches) if b is not None])
    return singles, group


@pytest.mark.parametrize("adam", ["fused", "flat"])
@pytest.mark.parametrize("algo", ["pvp", "td3", "pvp-no-td", "pvp-cql"])
def test_each_stacked_td3_run_updates_bit_for_bit_as_its_single_learner(algo, adam):
    singles, group = _run_both(lambda s: _td3(algo, s, learning_starts=0, adam=adam), 3, 7, equal_human=algo == "pvp")
    for single, view in zip(singles, group.views, strict=True):
        assert _same(single.weights(), view.weights())
        state, mine = single.state_dict(), view.state_dict()
        for name in ("actor_opt", "critic_opt"):
            assert state[name]["t"] == mine[name]["t"]
            assert torch.equal(state[name]["m"], mine[name]["m"]) and torch.equal(state[name]["v"], mine[name]["v"])
        assert _same(state["actor_target"], mine["actor_target"])
        assert _same(state["critic_target"], mine["critic_target"])
        assert torch.equal(single.generator.get_state(), view.generator.get_state())


@pytest.mark.parametrize("adam", ["fused", "flat"])
def test_a_run_without_a_batch_keeps_its_state_while_its_group_updates(adam):
    skip = lambda k, i: k == 1 and i < 3  # noqa: E731 - run 1 starts three updates late
    singles, group = _run_both(lambda s: _td3("pvp", s, learning_starts=0, max_grad_norm=0.5, adam=adam), 3, 6,
                               skip=skip)
    for single, view in zip(singles, group.views, strict=True):
        assert _same(single.weights(), view.weights())
        assert single.n_updates == view.learner.n_updates


@pytest.mark.parametrize("adam", ["fused", "flat"])
@pytest.mark.parametrize("algo", ["pvp", "dqn"])
def test_each_stacked_dqn_run_updates_bit_for_bit_as_its_single_learner(algo, adam):
    skip = lambda k, i: k == 0 and i < 2  # noqa: E731
    singles, group = _run_both(lambda s: _dqn(algo, s, learning_starts=0, adam=adam), 3, 5, discrete=True, skip=skip)
    for single, view in zip(singles, group.views, strict=True):
        assert _same(single.weights(), view.weights())
        assert _same(single.state_dict()["q_target"], view.state_dict()["q_target"])


def test_a_grouped_runs_state_loads_into_a_single_learner_and_back():
    _, group = _run_both(lambda s: _td3("pvp", s, learning_starts=0), 2, 3)
    state = group.views[1].state_dict()
    assert all(t.untyped_storage().nbytes() == t.numel() * t.element_size()
               for t in state["actor"].values())  # cloned out of the stack, not views of it
    single = _td3("pvp", 7, learning_starts=0)
    single.load_state_dict(state)
    assert _same(single.weights(), group.views[1].weights())
    other = _td3("pvp", 9, learning_starts=0)
    group.views[0].load_state_dict(other.state_dict())
    assert _same(group.views[0].weights(), other.weights())
    assert _same(group.views[1].weights(), single.weights())  # its neighbour in the stack is untouched


@pytest.mark.parametrize("discrete", [False, True])
def test_a_bf16_update_moves_the_weights_as_the_fp32_update_does(discrete):
    def step(precision):
        make = (lambda s: _dqn("pvp", s, learning_starts=0, precision=precision)) if discrete else \
            (lambda s: _td3("pvp", s, learning_starts=0, precision=precision))
        learners = [make(s) for s in range(2)]
        before = [x.weights() for x in learners]
        before = [{k: v.clone() for k, v in w.items()} for w in before]
        group = (StackedDQN if discrete else StackedTD3)(learners)
        gen = torch.Generator().manual_seed(3)
        group.update([_batch(gen, discrete, True) for _ in range(2)])
        return [torch.cat([(v.weights()[k] - w0[k]).flatten() for k in w0]) for v, w0 in zip(group.views, before,
                                                                                              strict=True)]
    for full, half in zip(step("fp32"), step("bf16"), strict=True):
        assert not torch.equal(full, half)  # the matmuls did run in bf16
        assert torch.nn.functional.cosine_similarity(full, half, dim=0) > 0.9
