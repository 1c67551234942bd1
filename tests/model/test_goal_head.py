import math

import pytest
import torch

from dgnav.model.goal_head import GoalHead, goal_error_m, goal_loss, token_offsets_m


def features(*polar):
    """(1, N, 7) position features of tokens at (bearing_rad, distance_m); STOP first, all zero."""
    pos = torch.zeros(1, 1 + len(polar), 7)
    for i, (b, d) in enumerate(polar, start=1):
        pos[0, i, 0], pos[0, i, 1], pos[0, i, 4] = math.sin(b), math.cos(b), d / 30.0
    return pos


def test_tokens_are_placed_ahead_and_to_the_left_in_metres():
    off = token_offsets_m(features((0.0, 2.0), (math.pi / 2, 3.0), (-math.pi / 2, 1.0)))[0]
    assert torch.allclose(off, torch.tensor([[0.0, 0], [2, 0], [0, 3], [0, -1]]), atol=1e-5)  # STOP at the origin


def test_the_score_falls_with_the_distance_from_the_predicted_goal():
    head = GoalHead(4)
    with torch.no_grad():  # the goal predicted 5 m ahead, whatever the state
        head.mlp[-1].weight.zero_()
        head.mlp[-1].bias.copy_(torch.tensor([0.5, 0.0]))
    goal, score = head(torch.randn(1, 4), features((0.0, 5.0), (math.pi / 2, 5.0)))
    assert goal[0].tolist() == pytest.approx([5.0, 0.0])
    # scale starts at 0.1 per metre: STOP 5 m from the goal, the ghost on it, the one to the left hypot(5, 5)
    assert score[0].tolist() == pytest.approx([-0.5, 0.0, -0.1 * math.hypot(5, 5)], abs=1e-3)


def test_goal_loss_is_huber_over_the_known_targets_only():
    goal = torch.tensor([[1.0, 0.0], [0.0, 0.0], [9.0, 9.0]], requires_grad=True)
    target = torch.tensor([[1.5, 0.0], [3.0, 0.0], [float("nan")] * 2])
    # step 0: 0.5 * 0.5^2 = 0.125; step 1: 3 - 0.5 = 2.5; step 2 unknown
    assert float(goal_loss(goal, target).detach()) == pytest.approx((0.125 + 2.5) / 2)
    assert goal_error_m(goal, target).tolist() == pytest.approx([0.5, 3.0])
    none = goal_loss(goal, torch.full((3, 2), float("nan")))
    none.backward()
    assert float(none.detach()) == 0.0 and goal.grad is not None
