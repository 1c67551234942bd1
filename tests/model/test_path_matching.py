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


def test_the_head_scores_one_logit_per_state():
    assert PathMatchHead(16)(torch.randn(5, 16)).shape == (5,)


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
