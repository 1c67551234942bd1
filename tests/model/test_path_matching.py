from dataclasses import replace

import pytest
import torch

from dgnav.model.path_matching import PathMatchHead, match_accuracy, match_loss
from dgnav.model.policy import DGNavPlanner
from tests.model.test_policy import SMALL, make_inputs


def test_match_loss_is_the_cross_entropy_of_the_own_instruction_among_valid_candidates():
    logits = torch.tensor([[2.0, 1.0, 0.0], [0.0, 3.0, 1.0], [5.0, 9.0, 9.0]])
    valid = torch.tensor([[True, True, True], [True, True, False], [True, False, False]])
    # row 2 has no valid negative: left out; row 1's third candidate is masked
    want = (torch.logsumexp(torch.tensor([2.0, 1.0, 0.0]), 0) - 2.0 + torch.logsumexp(torch.tensor([0.0, 3.0]), 0)) / 2
    assert float(match_loss(logits, valid)) == pytest.approx(float(want))
    assert match_accuracy(logits, valid) == (1, 2)
    none = torch.zeros(2, 3, requires_grad=True)
    loss = match_loss(none, torch.tensor([[True, False, False]] * 2))
    loss.backward()
    assert float(loss.detach()) == 0.0 and none.grad is not None


def test_the_head_scores_each_state_by_its_mlp_and_learns_to_rank_an_own_instruction_first():
    torch.manual_seed(0)
    head = PathMatchHead(16)
    states = torch.randn(6, 16)
    assert torch.allclose(head(states), head.mlp(states)[:, 0])  # one logit per state, from that state alone
    assert torch.allclose(head(states)[2:3], head(states[2:3]))
    # 2 routes x 3 candidates (own first): a few steps of match_loss put every own candidate on top
    valid = torch.ones(2, 3, dtype=torch.bool)
    opt = torch.optim.Adam(head.parameters(), lr=1e-2)
    first = float(match_loss(head(states).view(2, 3), valid))
    for _ in range(100):
        loss = match_loss(head(states).view(2, 3), valid)
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert float(loss) < 0.1 * first and match_accuracy(head(states).view(2, 3), valid) == (2, 2)


def test_a_matching_planner_scores_as_one_without_the_head():
    torch.manual_seed(0)
    plain = DGNavPlanner(SMALL).eval()
    torch.manual_seed(0)
    matching = DGNavPlanner(replace(SMALL, path_matching=True)).eval()
    x = make_inputs()
    out = matching(x)
    assert torch.equal(out["logits"], plain(x)["logits"])  # the head is made last: the rest starts alike
    assert out["match_logits"].shape == (x.node_type.shape[0],) and "match_logits" not in plain(x)
    assert "path_matching" not in SMALL.to_dict() and replace(SMALL, path_matching=True).to_dict()["path_matching"]
