import math
from dataclasses import replace

import pytest
import torch

from dgnav.model.planner_inputs import NODE_VISITED, masked_mean
from dgnav.model.policy import DGNavPlanner
from dgnav.model.route_alignment import RouteAlignment, alignment_accuracy, alignment_loss
from tests.model.test_policy import SMALL, make_inputs


def test_alignment_loss_is_the_symmetric_infonce_without_same_path_negatives():
    logits = torch.tensor([[3.0, 1.0, 0.0], [0.0, 0.5, 4.0], [1.0, 2.0, 1.5]])  # (routes, instructions)
    same = torch.zeros(3, 3, dtype=torch.bool)
    same[1, 2] = same[2, 1] = True  # routes 1 and 2 follow one path: not each other's negatives
    lse = lambda *v: float(torch.logsumexp(torch.tensor(v), 0))  # noqa: E731
    rows = (lse(3, 1, 0) - 3) + (lse(0, 0.5) - 0.5) + (lse(1, 1.5) - 1.5)  # route -> its instruction
    cols = (lse(3, 0, 1) - 3) + (lse(1, 0.5) - 0.5) + (lse(0, 1.5) - 1.5)  # instruction -> its route
    assert float(alignment_loss(logits, same)) == pytest.approx((rows + cols) / 6)
    # routes 1 and 2 score each other's instruction highest; masked, each wins with its own
    assert alignment_accuracy(logits, same) == (3, 3)
    assert alignment_accuracy(logits, torch.zeros(3, 3, dtype=torch.bool)) == (1, 3)


def test_alignment_logits_are_scaled_cosines_and_chance_at_equal_embeddings():
    head = RouteAlignment(16, dim=8)
    logits = head(torch.randn(5, 16), torch.randn(5, 16)).detach()
    assert logits.shape == (5, 5) and float(logits.abs().max()) <= 1 / 0.07 + 1e-4
    flat = torch.zeros(4, 4)
    assert float(alignment_loss(flat, torch.zeros(4, 4, dtype=torch.bool))) == pytest.approx(math.log(4))
    with torch.no_grad():
        head.log_scale.fill_(10.0)  # capped at a scale of 100
    assert float(head(torch.randn(2, 16), torch.randn(2, 16)).detach().abs().max()) <= 100 + 1e-3


def test_an_aligning_planner_scores_as_one_without_it_and_pools_its_visited_tokens():
    torch.manual_seed(0)
    plain = DGNavPlanner(SMALL).eval()
    torch.manual_seed(0)
    aligning = DGNavPlanner(replace(SMALL, route_alignment=True)).eval()
    x = make_inputs(b=3)
    assert torch.equal(aligning(x)["logits"], plain(x)["logits"])  # made last: the rest starts alike
    _, _, pooled, v0 = aligning.input_tokens(x)
    want = aligning.aligner(pooled, masked_mean(v0, x.node_type == NODE_VISITED))
    assert torch.allclose(aligning.alignment_logits(x), want) and want.shape == (3, 3)
    with pytest.raises(ValueError, match="route_alignment"):
        plain.alignment_logits(x)
    assert "route_alignment" not in SMALL.to_dict()
