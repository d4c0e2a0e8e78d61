"""The value learners' objectives (pvp_hitl/learners/objectives.py): J = J_TD + c·J_proxy over a leading K axis,
against hand-computed values, and K runs at once equal to each run alone."""

import pytest
import torch

from pvp_hitl.config import LearnerConfig
from pvp_hitl.learners.buffers import Batch
from pvp_hitl.learners.objectives import as_stack, dqn_objective, stack_batches, td3_objective
from pvp_hitl.learners.variants import resolve_learner_config, variant

GAMMA = 0.9


def _cfg(algo, discrete, **overrides):
    return resolve_learner_config(LearnerConfig(gamma=GAMMA, **overrides), variant(algo, discrete=discrete))


def _batch(n=2, action_dim=None, seed=0):
    g = torch.Generator().manual_seed(seed)
    shape = (n,) if action_dim is None else (n, action_dim)
    pick = (lambda: torch.randint(0, 3, shape, generator=g)) if action_dim is None else \
        (lambda: torch.rand(shape, generator=g) * 2 - 1)
    a_n, a_h = pick(), pick()
    intervene = torch.tensor([1.0, 0.0] * (n // 2))
    action = torch.where(intervene.bool().view(-1, *([1] * (len(shape) - 1))), a_h, a_n)
    return Batch(obs=torch.zeros(n, 2), next_obs=torch.zeros(n, 2), action_novice=a_n, action_human=a_h,
                 action=action, reward=torch.rand(n, generator=g), done=torch.tensor([0.0, 1.0] * (n // 2)),
                 intervene=intervene, takeover_start=intervene.clone())


def test_the_dqn_target_is_the_max_over_the_next_actions():
    v, cfg = variant("dqn", discrete=True), _cfg("dqn", True)
    b = Batch(obs=torch.zeros(1, 2), next_obs=torch.zeros(1, 2), action_novice=torch.tensor([0]),
              action_human=torch.tensor([0]), action=torch.tensor([1]), reward=torch.tensor([2.0]),
              done=torch.zeros(1), intervene=torch.zeros(1), takeover_start=torch.zeros(1))
    q_all, next_q = torch.tensor([[[0.0, 1.0, 0.0]]]), torch.tensor([[[3.0, -1.0, 5.0]]])
    loss, terms = dqn_objective(v, cfg, q_all, next_q, as_stack(b), None)
    y = 2.0 + GAMMA * 5.0  # reward + γ max_a' Q̂(s', a'): the min (-1) or the mean would give another value
    assert terms["td"].item() == pytest.approx(0.5 * (1.0 - y) ** 2) and loss.shape == (1,)


def test_the_dqn_pv_term_labels_the_human_action_and_the_novices_on_intervened_rows():
    v, cfg = variant("pvp", discrete=True), _cfg("pvp", True)
    b = _batch()
    q_all = torch.tensor([[[0.5, -0.5, 0.25], [1.0, 2.0, 3.0]]])
    differ = (b.action_human != b.action_novice).float()[None]
    _, terms = dqn_objective(v, cfg, q_all, None if not v.td else q_all, as_stack(b), differ)
    q_h, q_n = q_all[0, 0, b.action_human[0]], q_all[0, 0, b.action_novice[0]]
    expected = ((q_h - 1) ** 2 + differ[0, 0] * (q_n + 1) ** 2) / 2  # row 1 is not intervened; N = 2
    assert terms["pv"].item() == pytest.approx(expected.item())


def test_the_td3_target_is_the_min_of_the_twin_target_critics():
    v, cfg = variant("td3", discrete=False), _cfg("td3", False)
    b = _batch(action_dim=1)
    next_q = torch.tensor([[[1.0, 4.0], [2.0, -3.0]]])  # (K, critic, B): the min per row is 1 and -3
    q_behavior = torch.tensor([[[0.0, 0.0], [1.0, 1.0]]])
    _, terms = td3_objective(v, cfg, next_q=next_q, b=as_stack(b), n_batch=2, q_behavior=q_behavior)
    y = b.reward + GAMMA * (1 - b.done) * torch.tensor([1.0, -3.0])
    expected = sum(0.5 * ((q_behavior[0, k] - y) ** 2).mean() for k in range(2))
    assert terms["td"].item() == pytest.approx(expected.item())


@pytest.mark.parametrize("algo", ["pvp", "pvp-cql", "pvp-no-td", "pvp-reward"])
def test_k_runs_at_once_give_each_runs_own_dqn_objective(algo):
    v, cfg = variant(algo, discrete=True), _cfg(algo, True)
    batches = [_batch(n=4, seed=s) for s in range(3)]
    q, next_q = torch.randn(3, 4, 3), torch.randn(3, 4, 3)
    differ = torch.stack([(x.action_human != x.action_novice).float() for x in batches])
    loss, terms = dqn_objective(v, cfg, q, next_q, stack_batches(batches, torch.device("cpu")), differ)
    for k, x in enumerate(batches):
        alone, alone_terms = dqn_objective(v, cfg, q[k:k + 1], next_q[k:k + 1], as_stack(x), differ[k:k + 1])
        assert torch.equal(loss[k:k + 1], alone) and all(torch.equal(t[k:k + 1], alone_terms[n])
                                                         for n, t in terms.items())


@pytest.mark.parametrize("algo", ["pvp", "td3", "pvp-released"])
def test_k_runs_at_once_give_each_runs_own_td3_objective(algo):
    v, cfg = variant(algo, discrete=False), _cfg(algo, False)
    batches = [_batch(n=4, action_dim=2, seed=s) for s in range(2)]
    b = stack_batches(batches, torch.device("cpu"))
    q = {name: torch.randn(2, 2, 4) for name in ("next", "behavior", "human", "novice")}
    label = b.intervene * (1 - b.takeover_start) if v.released else b.intervene
    differ = torch.ones(2, 4)
    args = dict(q_behavior=q["behavior"], q_human=q["human"], q_novice=q["novice"], label=label, differ=differ)
    loss, _ = td3_objective(v, cfg, next_q=q["next"], b=b, n_batch=4, **args)
    for k, x in enumerate(batches):
        alone, _ = td3_objective(v, cfg, next_q=q["next"][k:k + 1], b=as_stack(x), n_batch=4,
                                 **{n: t[k:k + 1] for n, t in args.items()})
        assert torch.equal(loss[k:k + 1], alone)


def test_a_run_without_a_batch_is_stacked_as_zeros():
    b = stack_batches([None, _batch()], torch.device("cpu"))
    assert b.obs.shape == (2, 2, 2) and torch.equal(b.action[0], torch.zeros(2, dtype=torch.int64))
    assert torch.equal(b.reward[1], _batch().reward) and b.cost is None
