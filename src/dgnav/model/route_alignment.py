"""Instruction-route alignment (ours, off by default; ``PlannerConfig.route_alignment``).

A dual-encoder (CLIP-style) task for the planner's own encoders, with a gradient from the first
update. Instruction-path matching through the graph transformer (:mod:`dgnav.model.path_matching`)
never left chance on the quick profile: a score read after the word attention can use the words
only once that attention picks the right ones. Here each side is pooled with no cross-attention.
For a rollout's last step, whose map holds the whole route walked:

    t = Linear(W_L)                          the planner's pooled words (docs/design.md 2.2)
    r = Linear(mean_{i visited} v0_i)        v0: the planner's input tokens (panorama, position
                                             features from the last pose, type; normalised)
    logits_ab = exp(s) cos(t_a, r_b)         s learned, from log(1 / 0.07), capped at log 100

over R routes and their R instructions, trained with the symmetric InfoNCE (:func:`alignment_loss`;
CLIP's), another route of the same path being no negative. So the word space and the view space
are aligned before the graph transformer's cross-attention has to use them.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

ALIGN_ROUTES, ALIGN_DIM = 32, 128  # routes per training update; embedding width


class RouteAlignment(nn.Module):
    def __init__(self, hidden: int, dim: int = ALIGN_DIM):
        super().__init__()
        self.text = nn.Linear(hidden, dim)
        self.route = nn.Linear(hidden, dim)
        self.log_scale = nn.Parameter(torch.tensor(math.log(1 / 0.07)))

    def forward(self, text: torch.Tensor, route: torch.Tensor) -> torch.Tensor:
        """text, route (R, D) -> logits (R routes, R instructions)."""
        t = F.normalize(self.text(text), dim=-1)
        r = F.normalize(self.route(route), dim=-1)
        return self.log_scale.clamp(max=math.log(100)).exp() * r @ t.T


def without_same_path(logits: torch.Tensor, same_path: torch.Tensor) -> torch.Tensor:
    """logits (R, R) with the pairs of one path (``same_path``, bool) set to -inf, the diagonal kept."""
    own = torch.eye(logits.shape[0], dtype=torch.bool, device=logits.device)
    return logits.masked_fill(same_path & ~own, float("-inf"))


def alignment_loss(logits: torch.Tensor, same_path: torch.Tensor) -> torch.Tensor:
    """Symmetric InfoNCE of logits (R, R) with route a's own instruction at a; ``same_path`` (R, R)
    bool marks pairs of one path, which are left out as negatives."""
    masked = without_same_path(logits, same_path)
    target = torch.arange(logits.shape[0], device=logits.device)
    return (F.cross_entropy(masked, target) + F.cross_entropy(masked.T, target)) / 2


def alignment_accuracy(logits: torch.Tensor, same_path: torch.Tensor) -> tuple[int, int]:
    """(routes whose own instruction scores highest among those of the other paths, routes)."""
    masked = without_same_path(logits, same_path)
    return int((masked.argmax(-1) == torch.arange(len(masked), device=logits.device)).sum()), len(masked)
