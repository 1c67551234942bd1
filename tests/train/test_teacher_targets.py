import math

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from dgnav.errors import ConfigError
from dgnav.train.planner import PlannerTrainConfig
from dgnav.train.teacher_targets import return_weighted_loss, soft_target_loss, soft_teacher_targets


def test_the_return_weight_scales_the_cross_entropy_of_the_steps_that_go_back():
    logits = torch.tensor([[2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 3.0]])
    labels = torch.tensor([1, 1, 0])
    ce = torch.nn.functional.cross_entropy(logits, labels, reduction="none")
    back = torch.tensor([True, False, False])
    assert return_weighted_loss(logits, labels, back, 3.0) == pytest.approx(float(3 * ce[0] + ce[1] + ce[2]) / 5)
    assert return_weighted_loss(logits, labels, back, 1.0) == pytest.approx(float(ce.mean()))
    none_back = torch.zeros(3, dtype=torch.bool)
    assert return_weighted_loss(logits, labels, none_back, 3.0) == pytest.approx(float(ce.mean()))
    with pytest.raises(ConfigError, match="return_weight"):
        PlannerTrainConfig(return_weight=0.0)
    assert "return_weight" not in PlannerTrainConfig().to_dict()
    assert PlannerTrainConfig(return_weight=3.0).to_dict()["return_weight"] == 3.0


def test_soft_targets_credit_each_ghost_by_how_much_further_from_the_goal_it_is():
    node_type = torch.tensor([[0, 1, 2, 2, 2], [0, 1, 1, 2, 3], [0, 1, 2, 2, 3], [0, 1, 2, 2, 3]])
    labels = torch.tensor([3, 0, 2, 3])
    d = [np.array([2.0, 1.0, np.inf]), np.array([5.0]), np.array([3.0, 1.0]), None]
    t = soft_teacher_targets(node_type, labels, d, 0.5)
    w = math.exp(-1.0 / 0.5)
    assert t[0].tolist() == pytest.approx([0, 0, w / (1 + w), 1 / (1 + w), 0])  # the unreachable ghost: 0
    assert t[1].tolist() == [1, 0, 0, 0, 0]  # STOP keeps its one-hot target
    assert t[2].tolist() == [0, 0, 1, 0, 0]  # the nearest ghost is not the label: one-hot
    assert t[3].tolist() == [0, 0, 0, 1, 0]  # distances unknown: one-hot
    inf = soft_teacher_targets(node_type[3:], labels[3:], [np.array([np.inf, np.inf])], 0.5)
    assert inf[0].tolist() == [0, 0, 0, 1, 0]  # no ghost reachable: one-hot
    logits = torch.tensor([[0.1, -math.inf, 0.3, 1.0, 0.0]] * 4)
    one_hot = F.one_hot(labels, 5).float()
    assert soft_target_loss(logits, one_hot) == pytest.approx(float(F.cross_entropy(logits, labels)))
    manual = -(t[0, 2] * torch.log_softmax(logits[0], -1)[2] + t[0, 3] * torch.log_softmax(logits[0], -1)[3])
    assert soft_target_loss(logits[:1], t[:1]) == pytest.approx(float(manual))
    with pytest.raises(ValueError, match="ghost distances"):
        soft_teacher_targets(node_type[:1], labels[:1], [np.array([1.0])], 0.5)
    with pytest.raises(ConfigError, match="soft_target_m"):
        PlannerTrainConfig(soft_target_m=-1.0)
    with pytest.raises(ConfigError, match="combined"):
        PlannerTrainConfig(soft_target_m=0.5, return_weight=3.0)
    assert "soft_target_m" not in PlannerTrainConfig().to_dict()
    assert PlannerTrainConfig(soft_target_m=0.5).to_dict()["soft_target_m"] == 0.5
