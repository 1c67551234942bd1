from dataclasses import replace

import pytest
import torch

from dgnav.errors import ConfigError
from dgnav.model.policy import DGNavPlanner
from dgnav.train.alignment_pretraining import pretrain_alignment
from dgnav.train.planner import PlannerTrainConfig, load_planner, train_planner
from dgnav.train.step_samples import StepSamples
from tests.train.test_planner_training import PLANNER, rollouts, words  # noqa: F401 (rollouts is a fixture)

ALIGNING = replace(PLANNER, route_alignment=True)


def fresh():
    torch.manual_seed(0)
    return DGNavPlanner(ALIGNING)


def test_pretraining_lowers_the_alignment_loss_and_repeats_exactly(rollouts):  # noqa: F811
    data, _ = rollouts
    seen = []
    losses = pretrain_alignment(fresh(), StepSamples(data, words()), 40, lr=3e-3, progress=False, every=20,
                                report=lambda u, loss: seen.append(u))
    assert len(losses) == 40 and seen == [20, 40]
    assert sum(losses[-5:]) < sum(losses[:5])  # four routes, two instructions: learnable
    again = pretrain_alignment(fresh(), StepSamples(data, words()), 40, lr=3e-3, progress=False)
    assert again == losses
    with pytest.raises(ConfigError, match="route_alignment"):
        pretrain_alignment(DGNavPlanner(PLANNER), StepSamples(data, words()), 1, lr=1e-3, progress=False)
    with pytest.raises(ConfigError, match="at least 2"):
        pretrain_alignment(fresh(), StepSamples(data[:1], words()), 1, lr=1e-3, progress=False)


def test_stage_a_starts_from_the_pretrained_weights(rollouts, tmp_path):  # noqa: F811
    data, _ = rollouts
    samples = StepSamples(data, words())
    base = PlannerTrainConfig(epochs=1, rollouts_per_batch=2, lr=1e-3, planner=ALIGNING, align_weight=0.0)
    plain = train_planner(samples, samples, tmp_path / "plain", base, progress=False)
    pre = train_planner(samples, samples, tmp_path / "pre", replace(base, align_pretrain_updates=5), progress=False)
    assert pre["epochs"][-1]["train_loss"] != plain["epochs"][-1]["train_loss"]
    a, b = load_planner(tmp_path / "plain" / "planner.pt"), load_planner(tmp_path / "pre" / "planner.pt")
    assert not torch.equal(a.text_proj[0].weight, b.text_proj[0].weight)
    assert replace(base, align_pretrain_updates=5).to_dict()["align_pretrain_updates"] == 5
    assert "align_pretrain_updates" not in base.to_dict()
    with pytest.raises(ConfigError, match="align_pretrain_updates"):
        PlannerTrainConfig(align_pretrain_updates=5)  # needs the alignment head
    with pytest.raises(ConfigError, match="align_pretrain_updates"):
        replace(base, align_pretrain_updates=-1)
