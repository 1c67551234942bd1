"""Instruction-path matching (ours, off by default; ``PlannerConfig.path_matching``).

The planner's choices come mostly from the map: with the words shuffled across paths it agrees
with the teacher nearly as often (docs/findings.md). The paper's planner starts from cross-modal
pretraining on instruction-path pairs; ours starts from nothing. This head gives the words a task
of their own that the map alone cannot solve, in the style of the instruction-trajectory matching
of HAMT and DUET's pretraining. At the last recorded step of a rollout the map holds the whole
route walked, and the STOP token's final state s (it has attended to the words and the graph)
scores how well an instruction describes it:

    match(s) = MLP(s)                                    a scalar per (route, instruction)

Each route is scored against C candidate instructions (:meth:`StepSamples.match_batch
<dgnav.train.step_samples.StepSamples.match_batch>`): its own, the same words with "left" and
"right" swapped (a hard negative: the same landmarks, the turns the other way; left out where the
instruction names no side), and the instructions of other rollouts of the batch. Training adds
``match_weight`` x :func:`match_loss`, the cross-entropy of choosing its own among them.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

MATCH_ROUTES, MATCH_OTHERS = 8, 2  # routes per training batch; other rollouts' instructions per route (C = 2 + 2)


class PathMatchHead(nn.Module):
    def __init__(self, hidden: int):
        super().__init__()
        self.mlp = nn.Sequential(nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, 1))

    def forward(self, state: torch.Tensor) -> torch.Tensor:
        """state (B, D) -> match logit (B,)."""
        return self.mlp(state).squeeze(-1)


def match_loss(logits: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """Cross-entropy of candidate 0 (the route's own instruction); logits, valid (R, C), invalid
    candidates masked. Rows with no valid negative are left out; 0 (with a gradient) if every row is."""
    has = valid[:, 1:].any(-1) & valid[:, 0]
    if not bool(has.any()):
        return logits.sum() * 0.0
    masked = logits[has].masked_fill(~valid[has], float("-inf"))
    return F.cross_entropy(masked, torch.zeros(int(has.sum()), dtype=torch.long, device=logits.device))


def match_accuracy(logits: torch.Tensor, valid: torch.Tensor) -> tuple[int, int]:
    """(rows whose own instruction scores highest among its valid candidates, rows with a negative)."""
    has = valid[:, 1:].any(-1) & valid[:, 0]
    masked = logits[has].masked_fill(~valid[has], float("-inf"))
    return int((masked.argmax(-1) == 0).sum()), int(has.sum())
