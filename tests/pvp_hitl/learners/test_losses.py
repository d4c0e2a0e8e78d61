"""The learners' losses against hand-computed values on a tiny batch (paper Eq. 3-4, §4.2)."""

import numpy as np
import pytest
import torch

from pvp_hitl.config import LearnerConfig
from pvp_hitl.learners import losses
from pvp_hitl.learners.buffers import Batch
from pvp_hitl.learners.dqn import DQNLearner
from pvp_hitl.learners.td3 import TD3Learner
from pvp_hitl.learners.variants import resolve_learner_config, variant
from tests.pvp_hitl.learners.batches import continuous_batch as _continuous_batch
from tests.pvp_hitl.learners.batches import linear_q as _q

GAMMA = 0.9


def _td3(algo, **overrides):
    v = variant(algo, discrete=False)
    cfg = resolve_learner_config(LearnerConfig(hidden=[], gamma=GAMMA, target_policy_noise=0.0, **overrides), v)
    learner = TD3Learner(obs_dim=2, act_dim=1, cfg=cfg, variant=v, seed=0)
    # linear critics Q_i(s, a) = w_i · [s, a] + b_i, and a linear-tanh actor
    with torch.no_grad():
        layer = learner.critic.layers[0]
        layer.weight.copy_(torch.tensor([[[1.0], [0.0], [2.0]], [[0.0], [1.0], [-1.0]]]))
        layer.bias.copy_(torch.tensor([[[0.5]], [[0.0]]]))
        learner.critic_target.load_state_dict(learner.critic.state_dict())
        learner.actor_target.net[0].weight.zero_()
        learner.actor_target.net[0].bias.fill_(0.0)  # μ̂(s') = tanh(0) = 0
    return learner


def test_td3_pv_and_masked_td_losses_match_hand_computation():
    learner = _td3("pvp")
    b = _continuous_batch()
    _, terms = learner.critic_loss(b)
    s, s2 = b.obs.numpy(), b.next_obs.numpy()
    a, ah, an = b.action.numpy()[:, 0], b.action_human.numpy()[:, 0], b.action_novice.numpy()[:, 0]
    # reward-free target with μ̂(s') = 0: y = γ (1 - done) min_i Q̂_i(s', 0)
    y = [GAMMA * (1 - d) * _q(s2[i], 0.0).min() for i, d in enumerate([0.0, 1.0])]
    mask = [0.0, 1.0]  # TD masked at the takeover start
    td = sum(0.5 * np.mean([(mask[i] * (_q(s[i], a[i])[k] - y[i])) ** 2 for i in range(2)]) for k in range(2))
    pv = sum(np.mean([[1.0, 0.0][i] * ((_q(s[i], ah[i])[k] - 1) ** 2 + (_q(s[i], an[i])[k] + 1) ** 2)
                      for i in range(2)]) for k in range(2))
    assert terms["td"].item() == pytest.approx(td, rel=1e-6)
    assert terms["pv"].item() == pytest.approx(pv, rel=1e-6)


def test_td3_unmasked_td_with_reward_matches_hand_computation():
    learner = _td3("pvp-reward", stop_td_at_takeover_start=False)
    b = _continuous_batch()
    _, terms = learner.critic_loss(b)
    s, s2, a = b.obs.numpy(), b.next_obs.numpy(), b.action.numpy()[:, 0]
    y = [3.0 + GAMMA * _q(s2[0], 0.0).min(), 5.0]
    td = sum(0.5 * np.mean([(_q(s[i], a[i])[k] - y[i]) ** 2 for i in range(2)]) for k in range(2))
    assert terms["td"].item() == pytest.approx(td, rel=1e-6)


def test_td3_cql_objective_matches_hand_computation():
    learner = _td3("pvp-cql")
    b = _continuous_batch()
    _, terms = learner.critic_loss(b)
    s, ah, an = b.obs.numpy(), b.action_human.numpy()[:, 0], b.action_novice.numpy()[:, 0]
    cql = sum(np.mean([[1.0, 0.0][i] * (_q(s[i], an[i])[k] - _q(s[i], ah[i])[k]) for i in range(2)])
              for k in range(2))
    assert terms["cql"].item() == pytest.approx(cql, rel=1e-6)
    assert "pv" not in terms


def test_pvp_without_td_has_no_td_term():
    _, terms = _td3("pvp-no-td").critic_loss(_continuous_batch())
    assert set(terms) == {"pv"}


def _dqn(algo, **overrides):
    v = variant(algo, discrete=True)
    cfg = resolve_learner_config(LearnerConfig(gamma=GAMMA, **overrides), v)
    learner = DQNLearner((7, 7, 3), 3, cfg, v, seed=0, total_steps=100)
    with torch.no_grad():  # Q(s, ·) = the head's bias, whatever the state
        learner.q.head.weight.zero_()
        learner.q.head.bias.copy_(torch.tensor([0.5, -1.0, 2.0]))
        learner.q_target.load_state_dict(learner.q.state_dict())
        learner.q_target.head.bias.copy_(torch.tensor([1.0, 0.0, 3.0]))
    return learner


def _discrete_batch():
    zeros = torch.zeros((2, 7, 7, 3), dtype=torch.uint8)
    return Batch(obs=zeros, next_obs=zeros, action_novice=torch.tensor([2, 1]), action_human=torch.tensor([0, 1]),
                 action=torch.tensor([0, 1]), reward=torch.tensor([1.0, 2.0]), done=torch.tensor([0.0, 1.0]),
                 intervene=torch.tensor([1.0, 0.0]), takeover_start=torch.tensor([1.0, 0.0]))


def test_dqn_pv_and_td_losses_match_hand_computation():
    q = np.array([0.5, -1.0, 2.0])
    terms = _dqn("pvp").loss(_discrete_batch())[1]
    y = np.array([GAMMA * 3.0, 0.0])  # reward-free, max of the target Q, no bootstrap after done
    assert terms["td"].item() == pytest.approx(0.5 * np.mean((q[[0, 1]] - y) ** 2))  # ½: PV : TD = 1 : 1
    assert terms["pv"].item() == pytest.approx(np.mean([(q[0] - 1) ** 2 + (q[2] + 1) ** 2, 0.0]))


def test_dqn_td_stop_mask_and_cql_match_hand_computation():
    q = np.array([0.5, -1.0, 2.0])
    terms = _dqn("pvp-cql", stop_td_at_takeover_start=True).loss(_discrete_batch())[1]
    assert terms["td"].item() == pytest.approx(0.5 * np.mean([0.0, (q[1] - 0.0) ** 2]))
    assert terms["cql"].item() == pytest.approx(np.mean([q[2] - q[0], 0.0]))


def test_dqn_baseline_uses_the_task_reward_and_no_proxy_term():
    q = np.array([0.5, -1.0, 2.0])
    terms = _dqn("dqn").loss(_discrete_batch())[1]
    y = np.array([1.0 + GAMMA * 3.0, 2.0])
    assert set(terms) == {"td"}
    assert terms["td"].item() == pytest.approx(0.5 * np.mean((q[[0, 1]] - y) ** 2))


def _three_row_batch():
    """Row 0: a takeover start (a = a_h); row 1: a takeover's second step (a = a_h); row 2: the novice (a = a_n)."""
    return Batch(
        obs=torch.tensor([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]),
        next_obs=torch.zeros(3, 2),
        action_novice=torch.tensor([[0.5], [-0.5], [0.25]]),
        action_human=torch.tensor([[-0.5], [0.25], [0.0]]),
        action=torch.tensor([[-0.5], [0.25], [0.25]]),
        reward=torch.zeros(3), done=torch.zeros(3),
        intervene=torch.tensor([1.0, 1.0, 0.0]),
        takeover_start=torch.tensor([1.0, 0.0, 0.0]),
    )


def test_released_pv_loss_averages_every_row_scaled_by_the_label_fraction_unlike_the_paper():
    """pvp-released (metadriverse/pvp, pvp/pvp_td3.py): mean(I') · mean_i[(Q(s,a) − B)² + (Q(s,a_n) + B)²]
    over all rows, I' = I·(1 − takeover_start); the paper's J_PV:
    (1/N) Σ_i I_i[(Q(s,a_h) − B)² + d_i (Q(s,a_n) + B)²]."""
    b = _three_row_batch()
    s, a, ah, an = b.obs.numpy(), b.action.numpy()[:, 0], b.action_human.numpy()[:, 0], b.action_novice.numpy()[:, 0]
    label = np.array([0.0, 1.0, 0.0])  # the takeover start carries no label
    released = sum(label.mean() * np.mean([(_q(s[i], a[i])[k] - 1) ** 2 + (_q(s[i], an[i])[k] + 1) ** 2
                                           for i in range(3)]) for k in range(2))
    paper = sum(np.mean([[1.0, 1.0, 0.0][i] * ((_q(s[i], ah[i])[k] - 1) ** 2 + (_q(s[i], an[i])[k] + 1) ** 2)
                         for i in range(3)]) for k in range(2))
    assert _td3("pvp-released").critic_loss(b)[1]["pv"].item() == pytest.approx(released, rel=1e-6)
    assert _td3("pvp").critic_loss(b)[1]["pv"].item() == pytest.approx(paper, rel=1e-6)
    assert released != pytest.approx(paper, rel=1e-3)


def test_released_pv_loss_pulls_a_novice_rows_value_towards_zero():
    """On a novice row (a = a_n) the release's two terms are (Q − B)² + (Q + B)², minimised at Q(s, a_n) = 0;
    the paper's J_PV has no term there."""
    from pvp_hitl.learners.losses import released_proxy_value_loss

    q = torch.tensor([0.7, -0.4], requires_grad=True)  # two novice rows, Q(s, a) = Q(s, a_n)
    label = torch.tensor([1.0, 0.0])  # ψ' = 1/2 from some labelled row elsewhere in the batch
    released_proxy_value_loss(q, q, label, 1.0).backward()
    # d/dq of ψ'/N · [(q − 1)² + (q + 1)²] = ψ'/N · 4q
    assert q.grad.tolist() == pytest.approx([0.5 / 2 * 4 * 0.7, 0.5 / 2 * 4 * -0.4])


def test_released_dqn_uses_huber_td_without_the_half_and_no_label_at_the_takeover_start():
    q = np.array([0.5, -1.0, 2.0])
    terms = _dqn("pvp-released").loss(_discrete_batch())[1]
    y = np.array([GAMMA * 3.0, 0.0])
    err = q[[0, 1]] - y
    huber = np.where(np.abs(err) < 1, 0.5 * err ** 2, np.abs(err) - 0.5)
    assert terms["td"].item() == pytest.approx(np.mean(huber))
    assert terms["pv"].item() == 0.0  # the one intervened row is a takeover start: unlabelled


# -- the loss terms one by one, against hand-computed values -------------------------------------------
Q_H = torch.tensor([[0.5, 2.0, -1.0], [1.0, 0.0, 0.0]])  # two critics, three rows
Q_N = torch.tensor([[0.0, -1.0, 3.0], [-2.0, 1.0, 0.5]])
I = torch.tensor([1.0, 0.0, 1.0])  # noqa: E741 - the paper's intervention indicator
D = torch.ones(3)  # a_h ≠ a_n on every row


def test_proxy_value_loss_averages_over_the_whole_batch_and_sums_the_critics():
    # critic 1: rows 0 and 2: (0.5-1)^2 + (0+1)^2 = 1.25; (-1-1)^2 + (3+1)^2 = 20  -> 21.25 / 3
    # critic 2: (1-1)^2 + (-2+1)^2 = 1; (0-1)^2 + (0.5+1)^2 = 3.25                   -> 4.25 / 3
    assert losses.proxy_value_loss(Q_H, Q_N, I, 1.0, 3, D).item() == pytest.approx((21.25 + 4.25) / 3)
    # given only the intervened rows, averaged over the same N, the value is the same
    rows = I.nonzero().squeeze(1)
    got = losses.proxy_value_loss(Q_H[:, rows], Q_N[:, rows], I[rows], 1.0, 3, D[rows])
    assert got.item() == pytest.approx(25.5 / 3)


def test_cql_loss_is_the_intervened_gap_of_novice_over_human():
    # critic 1: (0-0.5) + (3+1) = 3.5; critic 2: (-2-1) + (0.5-0) = -2.5
    assert losses.cql_loss(Q_H, Q_N, I, 3).item() == pytest.approx((3.5 - 2.5) / 3)
    assert losses.proxy_loss("cql", Q_H, Q_N, I, 1.0, 3, D).item() == losses.cql_loss(Q_H, Q_N, I, 3).item()
    with pytest.raises(ValueError, match="unknown proxy loss 'kl'"):
        losses.proxy_loss("kl", Q_H, Q_N, I, 1.0, 3, D)


def test_td_target_is_reward_free_unless_a_reward_is_given():
    nxt, done = torch.tensor([2.0, 4.0]), torch.tensor([0.0, 1.0])
    assert losses.td_target(nxt, done, 0.5).tolist() == [1.0, 0.0]
    assert losses.td_target(nxt, done, 0.5, torch.tensor([1.0, 1.0])).tolist() == [2.0, 1.0]


def test_td_loss_masks_and_scales_per_critic():
    q, y = torch.tensor([[1.0, 3.0], [0.0, 0.0]]), torch.tensor([0.0, 1.0])
    assert losses.td_loss(q, y).item() == pytest.approx((1 + 4) / 2 + (0 + 1) / 2)
    assert losses.td_loss(q, y, torch.tensor([0.0, 1.0]), scale=0.5).item() == pytest.approx(0.5 * (4 / 2 + 1 / 2))


def test_intervention_cost_is_unit_or_one_minus_cosine_on_takeover_steps():
    a_h, a_n = torch.tensor([[1.0, 0.0], [1.0, 0.0]]), torch.tensor([[0.0, 1.0], [1.0, 0.0]])
    t = torch.tensor([0.0, 0.0])
    assert losses.intervention_cost(torch.tensor([1.0, 0.0]), t, a_h, a_n, "unit").tolist() == [1.0, 0.0]
    cosine = losses.intervention_cost(torch.tensor([1.0, 1.0]), t, a_h, a_n, "cosine")
    assert cosine.tolist() == pytest.approx([1.0, 0.0])


def test_weighted_mean_is_the_weighted_average():
    assert losses.weighted_mean(torch.tensor([1.0, 3.0]), torch.tensor([1.0, 3.0])).item() == pytest.approx(2.5)
    assert losses.weighted_mean(torch.tensor([1.0, 3.0])).item() == pytest.approx(2.0)


def test_lagrange_loss_raises_lambda_above_the_limit_and_lowers_it_below():
    log_lam = torch.zeros(1, requires_grad=True)
    losses.lagrange_loss(log_lam, torch.tensor([2.0, 4.0]), limit=1.0).backward()
    assert log_lam.grad.item() < 0  # descending the loss raises λ
    log_lam.grad = None
    losses.lagrange_loss(log_lam, torch.tensor([0.0]), limit=1.0).backward()
    assert log_lam.grad.item() > 0
