"""PlannerPolicy and the device its planner is on."""

import numpy as np
import pytest
import torch

from dgnav.agent.policies import PlannerPolicy
from dgnav.devices import OnDevice
from dgnav.errors import DgnavError
from dgnav.model.policy import DGNavPlanner
from dgnav.model.view_encoder import ViewEncoder, ViewEncoderConfig
from tests.train.test_stage_a_training import PLANNER


def test_a_planner_off_the_cpu_must_come_wrapped_in_on_device():
    """The policy reads the planner's outputs as numpy arrays: a bare planner on another device would
    fail deep in the first decision, so it is refused at once, naming the device and the wrapper."""
    encoder, words = ViewEncoder(ViewEncoderConfig(feature_dim=PLANNER.view_dim)), np.ones((5, 384), np.float32)
    torch.manual_seed(0)
    planner = DGNavPlanner(PLANNER)
    assert PlannerPolicy(planner, encoder, words).planner is planner  # on the CPU, as it is
    wrapped = OnDevice(planner)
    assert PlannerPolicy(wrapped, encoder, words).planner is wrapped
    with pytest.raises(DgnavError, match="a planner on meta must come wrapped in dgnav.devices.OnDevice"):
        PlannerPolicy(planner.to("meta"), encoder, words)
