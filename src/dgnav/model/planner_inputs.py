"""What the planner reads: the token layout and a batch of planning steps.

Token layout per sample (N = 1 + P + G): ``[STOP, visited_1 .. visited_P, ghost_1 .. ghost_G]``,
padded per batch; ``node_type`` marks each token (0 STOP, 1 visited, 2 ghost, 3 padding). Each
token has :data:`POS_FEATURES` position features (docs/design.md 2.5; :mod:`dgnav.model.policy`).
:func:`dgnav.model.batch.collate` builds :class:`PlannerInputs` from step records.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from dgnav.model.edge_fusion import DIST_SCALE_M  # that of the recorded features (agent.graph_inputs)

NODE_STOP, NODE_VISITED, NODE_GHOST, NODE_PAD = 0, 1, 2, 3
POS_FEATURES = 7
METRIC_SCALE_M = 3.0  # PlannerConfig.metric_positions: distances / 3 m, so 0.5-3 m apart is 0.17-1 apart
HERE_M = 0.05  # a token this close to the agent is at its own place (the current node)


@dataclass
class PlannerInputs:
    """A batch of B steps from R groups (rollouts); each group's instruction and panoramas are
    stored once (:func:`dgnav.model.batch.collate` builds this)."""

    words: torch.Tensor  # (R, L, text_dim)
    word_valid: torch.Tensor  # (R, L) bool
    step_group: torch.Tensor  # (B,) long: each step's group
    views: torch.Tensor  # (U, 12, view_dim): every panorama of the batch's groups
    visited_index: torch.Tensor  # (B, P) long, into U (padding slots point anywhere)
    ghost_sources: torch.Tensor  # (B, G, S) long, into the flattened U * 12 views
    ghost_source_valid: torch.Tensor  # (B, G, S) bool
    node_type: torch.Tensor  # (B, 1 + P + G) long
    pos_features: torch.Tensor  # (B, 1 + P + G, 7)
    dist_m: torch.Tensor  # (B, 1 + P + G, 1 + P + G)


def masked_mean(x: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    w = valid.float()[..., None]
    return (x * w).sum(1) / w.sum(1).clamp(min=1.0)


def metric_positions(pos_features: torch.Tensor) -> torch.Tensor:
    """(..., 7) position features as ``PlannerConfig.metric_positions`` reads them (docs/design.md 2.5):
    the Euclidean and path distances (features 4, 5) divided by :data:`METRIC_SCALE_M` rather than
    30 m, and no bearing (features 0, 1 zero) for tokens at the agent's own place. Recorded, such a
    token's bearing is atan2(0, 0) - heading = -heading, the agent's absolute world heading, a cue to
    recognise the place by rather than a direction (docs/findings.md, the planner issue's leads 2 and 5)."""
    here = pos_features[..., 4] * DIST_SCALE_M < HERE_M  # (...,); STOP and padding too: their features are 0
    out = pos_features.clone()
    out[..., 4:6] = out[..., 4:6] * (DIST_SCALE_M / METRIC_SCALE_M)
    out[..., 0:2] = out[..., 0:2].masked_fill(here[..., None], 0.0)
    return out
