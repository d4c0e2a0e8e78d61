"""The loss terms of pvp_hitl/learners/losses.py against hand-computed values."""

import pytest
import torch

from pvp_hitl.learners import losses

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
