"""dgnav.checkpoint: what a checkpoint must hold, and which one a loader accepts."""

import dataclasses
import random

import numpy as np
import pytest
import torch

from dgnav.checkpoint import load_checkpoint, restore_rng, rng_state, save_checkpoint
from dgnav.errors import ConfigError, DgnavError
from dgnav.mapping.waypoints import WaypointPredictorConfig, load_predictor
from dgnav.model.policy import PlannerConfig, load_planner
from dgnav.model.view_encoder import ViewEncoderConfig, load_view_encoder


def test_a_checkpoint_without_its_describing_keys_is_not_written(tmp_path):
    with pytest.raises(DgnavError, match=r"save_checkpoint: missing keys \['model_config', 'step'\]"):
        save_checkpoint(tmp_path / "a.pt", {"kind": "planner", "model": {}})
    assert not list(tmp_path.iterdir())


def test_a_checkpoint_of_another_kind_is_refused_by_name(tmp_path):
    path = tmp_path / "predictor.pt"
    save_checkpoint(path, {"kind": "waypoints", "model": {"w": torch.ones(2)}, "model_config": {}, "step": 3})
    assert load_checkpoint(path, "waypoints")["step"] == 3 and load_checkpoint(path)["kind"] == "waypoints"
    with pytest.raises(DgnavError, match=r"predictor.pt: a 'waypoints' checkpoint, expected 'planner'"):
        load_checkpoint(path, "planner")


@pytest.mark.parametrize("kind, config, load", [("planner", PlannerConfig, load_planner),
                                                ("waypoint_predictor", WaypointPredictorConfig, load_predictor),
                                                ("view_encoder", ViewEncoderConfig, load_view_encoder)])
def test_a_model_config_with_fields_this_code_lacks_is_refused_by_name(tmp_path, kind, config, load):
    """A checkpoint written by newer code (an option this version does not have) names the file and
    the fields, where the model's constructor would raise a bare TypeError."""
    path = tmp_path / f"{kind}.pt"
    fields = dataclasses.asdict(config()) | {"use_evisit": True, "zeta": 1}
    save_checkpoint(path, {"kind": kind, "model": {}, "model_config": fields, "step": 1})
    with pytest.raises(ConfigError, match=rf"{kind}.pt: its model config has field\(s\) \['use_evisit', 'zeta'\] "
                                          rf"that {config.__name__} does not have here"):
        load(path)


def test_restored_generators_repeat_their_draws():
    """rng_state / restore_rng: torch, python and the given numpy generator draw again what they drew
    after the state was taken."""
    gen = np.random.default_rng(5)
    state = rng_state(gen)
    first = (torch.rand(3), random.random(), gen.random())
    restore_rng(state, gen)
    again = (torch.rand(3), random.random(), gen.random())
    assert torch.equal(first[0], again[0]) and first[1:] == again[1:]
