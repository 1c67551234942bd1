import math
from dataclasses import replace

import pytest
import torch

from dgnav.model.policy import DGNavPlanner
from dgnav.model.sub_instruction import pointer_loss
from tests.model.test_policy import SMALL, make_inputs, permute


def test_pointer_loss_is_minus_log_the_mass_on_the_span():
    logits = torch.zeros(3, 4)
    logits[1, 3] = float("-inf")  # a padded word
    spans = torch.tensor([[1, 3], [0, 1], [-1, -1]])  # 2 of 4 words; 1 of 3 words; no span
    expected = (math.log(2) + math.log(3)) / 2
    assert float(pointer_loss(logits, spans)) == pytest.approx(expected, abs=1e-6)
    none = pointer_loss(logits.requires_grad_(), torch.full((3, 2), -1))
    assert float(none.detach()) == 0.0
    none.backward()  # still part of the graph
    sharp = torch.tensor([[0.0, 9.0, 9.0, 0.0]])
    assert float(pointer_loss(sharp, torch.tensor([[1, 3]]))) < 1e-3


def test_the_pointer_starts_silent_learns_and_is_saved_only_when_on():
    cfg = replace(SMALL, sub_instruction_pointer=True)
    assert "sub_instruction_pointer" not in SMALL.to_dict()  # planners saved before it existed still match
    assert cfg.to_dict()["sub_instruction_pointer"] is True
    torch.manual_seed(3)
    model = DGNavPlanner(cfg).eval()
    x = make_inputs()
    out = model(x)
    assert out["pointer_logits"].shape == x.words.shape[:2]
    # the match starts at zero: the scores are the planner's without the pointer
    model.pointer = None
    assert torch.equal(model(x)["logits"], out["logits"])
    model = DGNavPlanner(cfg).train()
    out = model(x)
    loss = torch.log_softmax(out["logits"], -1)[:, 4].sum().neg() + pointer_loss(
        out["pointer_logits"], torch.tensor([[1, 3], [2, 6]]))
    loss.backward()
    for name in ("pointer.query.weight", "pointer.key.weight", "pointer.match.weight"):
        assert model.get_parameter(name).grad is not None and model.get_parameter(name).grad.abs().sum() > 0, name
    with torch.no_grad():  # a non-zero match: still equivariant to ghost order, and the scores change
        model.pointer.match.weight.normal_()
    model.eval()
    perm = torch.tensor([2, 0, 3, 1])
    a, b = model(x)["logits"], model(permute(x, perm))["logits"]
    assert torch.allclose(b[:, 4:], a[:, 4:][:, perm], atol=1e-5)
    assert not torch.allclose(a, out["logits"].detach(), atol=1e-3)
