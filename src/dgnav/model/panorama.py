"""The panorama encoder (ETPNav style, docs/design.md 2.5) and graph-token pooling.

A visited pose has 12 cached view features f_k (Dv) from the frozen view encoder. The
encoder adds each view's angle feature (sin, cos of its offset k * 30 deg from the agent's
heading, and of its zero elevation) and runs a small transformer over the 12 views:

    t_k = Transformer(LN(W_f f_k + W_a [sin, cos, sin 0, cos 0]_k))_k    (B, P, 12, D)

Graph tokens: a visited node is the mean of its panorama's tokens; a ghost is the running
mean of the tokens of the candidate views that produced it (one per merged candidate),
given as indices into the flattened (U * 12) view tokens of the batch's panoramas.
"""

from __future__ import annotations

import math

import torch
from torch import nn


class PanoramaEncoder(nn.Module):
    def __init__(self, view_dim: int, hidden: int, heads: int, layers: int = 2, dropout: float = 0.1,
                 num_views: int = 12):
        super().__init__()
        offsets = torch.arange(num_views) * (2 * math.pi / num_views)
        angle = torch.stack([offsets.sin(), offsets.cos(), torch.zeros(num_views), torch.ones(num_views)], dim=1)
        self.register_buffer("angle_features", angle)  # (12, 4)
        self.view_proj = nn.Linear(view_dim, hidden)
        self.angle_proj = nn.Linear(4, hidden)
        self.norm = nn.LayerNorm(hidden)
        block = nn.TransformerEncoderLayer(hidden, heads, 4 * hidden, dropout, batch_first=True, norm_first=False)
        self.encoder = nn.TransformerEncoder(block, layers, enable_nested_tensor=False) if layers else None

    def forward(self, views: torch.Tensor) -> torch.Tensor:
        """views (B, P, 12, Dv) -> tokens (B, P, 12, D)."""
        b, p, k, _ = views.shape
        x = self.norm(self.view_proj(views) + self.angle_proj(self.angle_features))
        if self.encoder is not None:
            x = self.encoder(x.reshape(b * p, k, -1)).reshape(b, p, k, -1)  # views attend within a panorama
        return x


def visited_tokens(pano_tokens: torch.Tensor) -> torch.Tensor:
    """Mean over each panorama's views: (..., 12, D) -> (..., D)."""
    return pano_tokens.mean(dim=-2)


def ghost_tokens(pano_tokens: torch.Tensor, sources: torch.Tensor, source_valid: torch.Tensor) -> torch.Tensor:
    """Mean of contributing view tokens: pano_tokens (U, 12, D), sources (B, G, S) index the
    flattened U * 12 views -> (B, G, D)."""
    flat = pano_tokens.reshape(-1, pano_tokens.shape[-1])  # (U * 12, D)
    picked = flat[sources]  # (B, G, S, D)
    w = source_valid.float()[..., None]  # (B, G, S, 1)
    return (picked * w).sum(2) / w.sum(2).clamp(min=1.0)
