"""The sub-instruction pointer (ours, off by default; ``PlannerConfig.sub_instruction_pointer``).

The planner's scores come mostly from the map and the panoramas: its words are worth a few
points of teacher agreement, and an all-step training run erases what a first-step run
teaches them (docs/findings.md, "What erases the first-step reading"). The pointer gives the
words a job at every step. From the STOP token's final state s (it has attended to the words
and to the whole graph) it points at the words of the sub-instruction to follow now, and each
graph token is matched against what it read:

    a = softmax(q(s) . k(W)^T / sqrt(D))           over the L words          (pointer)
    r = a W                                         the current sub-instruction, (B, D)
    score_i += (M v_i) . r / sqrt(D)                v_i: token i before the graph layers

v_i is taken *before* the graph transformer, whose outputs for one step's ghosts can collapse onto
one another early in training; M starts at zero, so a new planner scores as it did without the
pointer. Training adds :func:`pointer_loss`: the negative log of the pointer's mass on the words of
the sub-instruction the agent should follow (:mod:`dgnav.data.sub_instructions`).
"""

from __future__ import annotations

import torch
from torch import nn


class SubInstructionPointer(nn.Module):
    def __init__(self, hidden: int):
        super().__init__()
        self.query, self.key = nn.Linear(hidden, hidden), nn.Linear(hidden, hidden)
        self.match = nn.Linear(hidden, hidden, bias=False)
        nn.init.zeros_(self.match.weight)

    def forward(self, state: torch.Tensor, words: torch.Tensor, word_valid: torch.Tensor,
                tokens: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """state (B, D), words (B, L, D), word_valid (B, L), tokens (B, N, D) ->
        (pointer logits (B, L), -inf at padding; score per token (B, N))."""
        scale = words.shape[-1] ** -0.5
        logits = torch.einsum("bd,bld->bl", self.query(state), self.key(words)) * scale
        logits = logits.masked_fill(~word_valid, float("-inf"))
        read = torch.einsum("bl,bld->bd", logits.softmax(-1), words)  # (B, D)
        return logits, torch.einsum("bnd,bd->bn", self.match(tokens), read) * scale


def pointer_loss(logits: torch.Tensor, spans: torch.Tensor) -> torch.Tensor:
    """Mean over the steps with a span of -log sum_{w in span} a_w; logits (B, L), spans (B, 2)
    word-piece [start, end), (-1, -1) where a step has none. 0 (with a gradient) if none has."""
    has = spans[:, 0] >= 0
    if not bool(has.any()):
        return logits.new_zeros(()) * logits.nan_to_num(0.0, 0.0, 0.0).sum()
    logits, spans = logits[has], spans[has]
    index = torch.arange(logits.shape[1], device=logits.device)[None]  # (1, L)
    inside = (index >= spans[:, :1]) & (index < spans[:, 1:])  # (B', L)
    return (logits.logsumexp(-1) - logits.masked_fill(~inside, float("-inf")).logsumexp(-1)).mean()
