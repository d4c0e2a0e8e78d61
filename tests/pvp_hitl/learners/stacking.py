"""Helpers of the stacked-learner tests (test_stacked.py, test_stacked_td3.py, test_stacked_dqn.py): single
learners and stacked groups of the same seeds, updated on the same random batches."""

import torch

from pvp_hitl.config import LearnerConfig
from pvp_hitl.learners.buffers import Batch
from pvp_hitl.learners.dqn import DQNLearner
from pvp_hitl.learners.stacked_dqn import StackedDQN
from pvp_hitl.learners.stacked_td3 import StackedTD3
from pvp_hitl.learners.td3 import TD3Learner
from pvp_hitl.learners.variants import resolve_learner_config, variant

OBS, ACT, B = 6, 2, 40  # every run's critic batch has ≥ 16 rows (docs/design.md, "The batched engine")


def td3(algo, seed, **cfg):  # fp32 unless asked: bit for bit is promised in fp32 ("auto" may be bf16 here)
    v = variant(algo, discrete=False)
    c = resolve_learner_config(LearnerConfig(hidden=[32, 32], **{"precision": "fp32", **cfg}), v)
    return TD3Learner(OBS, ACT, c, v, seed)


def dqn(algo, seed, **cfg):
    v = variant(algo, discrete=True)
    c = resolve_learner_config(LearnerConfig(**{"precision": "fp32", **cfg}), v)
    return DQNLearner((7, 7, 3), 3, c, v, seed, 1000)


def batch(gen, discrete=False, equal_human=False):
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


def same(a, b):
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def run_both(make, n_runs, n_updates, discrete=False, equal_human=False, skip=None):
    """Single learners and a stacked group of the same seeds on the same batches; ``skip(k, i)``: run k
    has no batch at update i (its buffers are still too small)."""
    singles = [make(seed) for seed in range(n_runs)]
    group_learners = [make(seed) for seed in range(n_runs)]
    group = (StackedDQN if discrete else StackedTD3)(group_learners)
    gens = [torch.Generator().manual_seed(100 + k) for k in range(n_runs)]
    for i in range(n_updates):
        batches = [None if skip and skip(k, i) else batch(gens[k], discrete, equal_human) for k in range(n_runs)]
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
