"""Evaluation stages' table notes, on hand-made inputs."""

import math

import torch

from dgnav.model.graph_transformer import NodeGate
from dgnav.stages import node_gate_note


def test_the_node_gate_starts_at_sigmoid_minus_8_and_its_value_is_what_it_multiplies_by():
    gate = NodeGate(8)
    v = torch.randn(2, 3, 8)
    assert torch.allclose(gate.value(v), torch.full((2, 3, 8), 1 / (1 + math.exp(8))))
    with torch.no_grad():
        gate.mlp[-1].bias.fill_(0.0)
    assert torch.allclose(gate(v), v * 1.5)  # sigmoid(0) = 0.5


def test_the_gate_note_says_which_gates_did_not_move():
    start = 1 / (1 + math.exp(8))
    note = node_gate_note({"gating": start * 1.1, "gating_dropout": start * 3})
    assert "gating 3.69e-04 (not moved" in note and "gating_dropout 1.01e-03." in note
    assert node_gate_note({}) == ""
