"""The resumable epoch loop: learning-rate warm-up on top of the per-epoch cosine schedule."""

import numpy as np
import pytest
import torch

from dgnav.errors import ConfigError
from dgnav.train.loop import FitSpec, fit


def steps_taken(tmp_path, warmup_updates: int) -> list[float]:
    """Adam with a constant gradient moves a weight by the learning rate at every update, so the
    weight's increments are the learning rates the loop used."""
    torch.manual_seed(0)
    model = torch.nn.Linear(1, 1, bias=False)
    torch.nn.init.zeros_(model.weight)
    seen = []

    def batch_loss(idx):
        seen.append(model.weight.item())
        return -model.weight.sum()  # gradient -1: the weight rises by lr per update

    spec = FitSpec("toy", {}, {}, epochs=2, batch_size=1, lr=0.1, weight_decay=0.0, seed=0, final_name="toy.pt",
                   warmup_updates=warmup_updates)
    fit(model, 3, batch_loss, lambda: {}, tmp_path / f"w{warmup_updates}", spec, progress=False)
    seen.append(model.weight.item())
    return np.diff(seen).tolist()


def test_warmup_scales_the_rate_linearly_then_hands_over_to_the_cosine_schedule(tmp_path):
    # cosine per epoch over 2 epochs: 0.1 in epoch 1, 0.05 in epoch 2
    assert steps_taken(tmp_path, 0) == pytest.approx([0.1, 0.1, 0.1, 0.05, 0.05, 0.05], rel=1e-4)
    assert steps_taken(tmp_path, 4) == pytest.approx([0.025, 0.05, 0.075, 0.05, 0.05, 0.05], rel=1e-4)


def test_negative_warmup_is_refused(tmp_path):
    spec = FitSpec("toy", {}, {}, 1, 1, 0.1, 0.0, 0, "toy.pt", warmup_updates=-1)
    with pytest.raises(ConfigError, match="warmup_updates"):
        fit(torch.nn.Linear(1, 1), 2, lambda idx: torch.zeros(()), lambda: {}, tmp_path, spec, progress=False)
