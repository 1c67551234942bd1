"""The Stage A training targets beyond the teacher's one-hot choice, and their losses.

For a step with logits z over the padded tokens [STOP, visited, ghosts] (unchoosable ones -inf)
and the teacher's token y:

* plain:          CE(z, y) (the paper's)
* return-weighted (``PlannerTrainConfig.return_weight`` w): sum_i w_i CE_i / sum_i w_i, with
  w_i = w where step i's label goes back to a frontier an earlier node saw first, else 1
* soft (``PlannerTrainConfig.soft_target_m`` tau): -sum_k t_k log softmax(z)_k with, for a move,
  t_g = exp(-(d_g - d_min) / tau) / sum_h exp(-(d_h - d_min) / tau) over the ghosts g, d_g the
  ghost's geodesic distance to the goal (:mod:`dgnav.train.goal_distances`); STOP steps keep t = onehot(y)

The return-weighted and the soft targets are ours, not the paper's.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from dgnav.model.planner_inputs import NODE_GHOST


def return_weighted_loss(logits: torch.Tensor, labels: torch.Tensor, goes_back: torch.Tensor,
                         weight: float) -> torch.Tensor:
    """Cross-entropy with the steps that go back (``goes_back``, (B,) bool) weighted by ``weight``:
    sum_i w_i CE_i / sum_i w_i, w_i = weight where step i goes back, else 1. The plain mean at 1."""
    w = 1.0 + (weight - 1.0) * goes_back.float()  # (B,)
    return (w * F.cross_entropy(logits, labels, reduction="none")).sum() / w.sum()


def soft_teacher_targets(node_type: torch.Tensor, labels: torch.Tensor, ghost_goal_m: list,
                         temperature_m: float) -> torch.Tensor:
    """(B, N) target distributions over the padded tokens (module doc). ``ghost_goal_m[i]`` (G_i,)
    holds step i's ghosts' distances to the goal in token order (None: unknown). A step keeps the
    one-hot target of its label where it is STOP, the distances are unknown or all infinite, or their
    nearest ghost is not the labelled one (positions not recovered exactly): then they cannot be trusted."""
    targets = torch.zeros(node_type.shape, dtype=torch.float32)
    targets[torch.arange(len(labels)), labels] = 1.0
    for i, d in enumerate(ghost_goal_m):
        if d is None or labels[i] == 0:
            continue
        cols = torch.nonzero(node_type[i] == NODE_GHOST).squeeze(1)  # (G_i,) this step's ghosts, in order
        d = torch.as_tensor(np.asarray(d, np.float32))
        if len(d) != len(cols):
            raise ValueError(f"step {i}: {len(d)} ghost distances for {len(cols)} ghosts")
        if not torch.isfinite(d.min()) or cols[int(torch.argmin(d))] != labels[i]:
            continue
        targets[i] = 0.0
        targets[i, cols] = torch.softmax(-(d - d.min()) / temperature_m, 0)  # inf distance -> 0
    return targets


def soft_target_loss(logits: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """Mean over steps of -sum_k t_k log softmax(logits)_k; tokens with t = 0 (also the -inf,
    unchoosable ones) contribute nothing. Equals the cross-entropy for one-hot targets."""
    logp = torch.log_softmax(logits, -1)
    return -torch.where(targets > 0, targets * logp, torch.zeros_like(logp)).sum(-1).mean()
