"""dgnav.checkpoint: what a checkpoint must hold, and which one a loader accepts."""

import random

import numpy as np
import pytest
import torch

from dgnav.checkpoint import load_checkpoint, restore_rng, rng_state, save_checkpoint
from dgnav.errors import DgnavError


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


def test_restored_generators_repeat_their_draws():
    """rng_state / restore_rng: torch, python and the given numpy generator draw again what they drew
    after the state was taken."""
    gen = np.random.default_rng(5)
    state = rng_state(gen)
    first = (torch.rand(3), random.random(), gen.random())
    restore_rng(state, gen)
    again = (torch.rand(3), random.random(), gen.random())
    assert torch.equal(first[0], again[0]) and first[1:] == again[1:]
