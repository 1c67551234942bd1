"""Start-frame features (ours, off by default; ``PlannerConfig.start_frame``): every token placed as
seen from where the episode began.

An instruction describes the route from the start ("turn left, walk down the hall, take the second
door on the right"). The position features (docs/design.md 2.5) place each token relative to the agent's
present pose, which changes with every move, so once the agent is off the route the frontier that
continues the instruction looks different at every step, and the planner almost never goes back
to it (docs/findings.md, "Off the route, the right move is mostly back"). These features place
each token in the frame of the episode's first planning pose, which no move changes:

    q_i = R(-dtheta) (p_i - s)          token i from the start, x along the start heading
    f_i = [sin b_i, cos b_i, |q_i| / 30, D(start node, i) / 30]

p_i is token i in the agent frame (:func:`~dgnav.model.goal_head.token_offsets_m`; STOP at the
agent), s and dtheta the start pose in that frame (:attr:`~dgnav.model.batch.StepRecord.start_pose`),
b_i = atan2(q_i) and D the map's path distances (the distance matrix's row of visited node 0,
token 1). The planner adds Linear(f_i) to each token, as it does its position features.
"""

from __future__ import annotations

import torch

from dgnav.model.edge_fusion import DIST_SCALE_M
from dgnav.model.goal_head import token_offsets_m

START_FEATURES = 4


def start_frame_features(pos_features: torch.Tensor, dist_m: torch.Tensor, start_pose: torch.Tensor) -> torch.Tensor:
    """pos_features (B, N, 7), dist_m (B, N, N), start_pose (B, 3) -> (B, N, 4) f_i (module doc)."""
    d = token_offsets_m(pos_features) - start_pose[:, None, :2]  # (B, N, 2) from the start, agent frame
    c, s = torch.cos(start_pose[:, 2:3]), torch.sin(start_pose[:, 2:3])  # (B, 1)
    qx, qy = c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]  # (B, N) R(-dtheta) d
    dist = torch.sqrt(qx.square() + qy.square() + 1e-12)
    near = dist < 1e-3  # at the start: no bearing
    sin_b = torch.where(near, torch.zeros_like(qy), qy / dist)
    cos_b = torch.where(near, torch.ones_like(qx), qx / dist)
    return torch.stack([sin_b, cos_b, dist / DIST_SCALE_M, dist_m[:, 1, :] / DIST_SCALE_M], -1)
