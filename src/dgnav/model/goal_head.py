"""The goal head (ours, off by default; ``PlannerConfig.goal_head``): where is the goal, and which
ghost is nearest it?

Off the instruction's route the geodesic teacher mostly goes back to a frontier left at an earlier
step, and the planner almost never does (docs/findings.md, "Off the route, the right move is
mostly back"). The teacher's rule is geometric: the ghost nearest the goal. On quick Stage A's
train states, the ghost *Euclidean*-nearest the true goal is the teacher's choice at 64 % of the
steps that go back (69 % of the others); with the goal known only to within 2 m (per axis) still
46 % (57 %); the planner agrees there at 16 %. So the head factors the decision as the teacher
does. From the STOP token's final state s (it has attended to the words and the whole graph):

    g = MLP(s)                                  predicted goal (B, 2), metres, agent frame
    score_i += -softplus(beta) * ||p_i - g||    p_i: token i in the agent frame; STOP at 0

p_i comes from the position features (bearing sin / cos, Euclidean distance / 30;
:mod:`dgnav.agent.graph_inputs`): p_i = d_i (cos b_i, sin b_i), x ahead, y to the left. STOP is
the agent's own place, so it scores highest when the goal is predicted here. Training adds
``goal_weight`` x :func:`goal_loss`, the Huber loss of g against the true goal in the agent frame
(:func:`dgnav.train.goal_distances.attach_goal_offsets`).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from dgnav.model.edge_fusion import DIST_SCALE_M

GOAL_SCALE_M = 10.0  # the head's output unit: goals lie a median 6 m from the agent in quick Stage A


def token_offsets_m(pos_features: torch.Tensor) -> torch.Tensor:
    """(B, N, 7) position features -> (B, N, 2) each token's place in the agent frame (m): x ahead,
    y to the left. STOP's features are zero, so it sits at the origin."""
    dist = pos_features[..., 4] * DIST_SCALE_M  # (B, N)
    return torch.stack([dist * pos_features[..., 1], dist * pos_features[..., 0]], -1)  # d (cos b, sin b)


class GoalHead(nn.Module):
    def __init__(self, hidden: int, init_scale_per_m: float = 0.1):
        super().__init__()
        self.mlp = nn.Sequential(nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, 2))
        self.beta = nn.Parameter(torch.tensor(math.log(math.expm1(init_scale_per_m))))  # softplus(beta) = init

    def forward(self, state: torch.Tensor, pos_features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """state (B, D), pos_features (B, N, 7) -> (goal (B, 2) in metres, score per token (B, N))."""
        goal = self.mlp(state) * GOAL_SCALE_M  # (B, 2)
        gap = (token_offsets_m(pos_features) - goal[:, None]).square().sum(-1).add(1e-6).sqrt()  # (B, N)
        return goal, -F.softplus(self.beta) * gap


def goal_loss(goal: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Huber loss (1 m) summed over x, y and averaged over the steps whose target is known; goal and
    target (B, 2) metres, target NaN where unknown. 0 (with a gradient) if none is."""
    known = ~target.isnan().any(-1)
    if not bool(known.any()):
        return goal.sum() * 0.0
    return F.smooth_l1_loss(goal[known], target[known], beta=1.0, reduction="sum") / int(known.sum())


def goal_error_m(goal: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """(K,) Euclidean error (m) of the predicted goals at the steps whose target is known."""
    known = ~target.isnan().any(-1)
    return (goal[known] - target[known]).norm(dim=-1)
