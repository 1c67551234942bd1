"""The depth-only waypoint predictor (after ETPNav's CWP, docs/design.md 2.5).

For a 12-view depth panorama d (B, 12, H, W) in metres:

1. per-view encoder: d is area-pooled to P x P, clipped to ``max_depth_m`` and scaled to
   [0, 1]; a 3-layer strided CNN and a linear layer give one token x_k (D) per view;
2. ``layers`` blocks of *neighbour attention*: view k attends to views k-1, k, k+1 (cyclic),
   each key/value tagged with a learned left/self/right embedding, so the block is
   equivariant to rotating the panorama by whole views:

       x_k <- x_k + MHA(LN(x_k), LN(x_j) + e_{j-k})_{j in {k-1,k,k+1}};  x_k <- x_k + FFN(LN(x_k));

3. a linear head gives 10 x 12 logits per view; view k covers angle bins 10k-5 ... 10k+4,
   so the (B, 12, 10, 12) output is reshaped to (B, 120, 12) and rolled by -5 bins.

It is trained with MSE against :func:`~dgnav.mapping.heatmap.ground_truth_heatmap` (peak
10). At inference, circular NMS keeps the 5 strongest peaks, as ETPNav does (it takes the top
peaks of a softmax over the map, with no height threshold); ``nms_threshold`` optionally drops
peaks below a height. An MSE-trained map is smooth, so its peaks stay well below the
ground truth's 10: an absolute threshold of 5 keeps almost nothing.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from dgnav.devices import module_device, resolve_device
from dgnav.errors import ConfigError, DgnavError
from dgnav.mapping.heatmap import HeatmapConfig, circular_nms, peaks_to_polar
from dgnav.sim.conventions import NUM_VIEWS


@dataclass(frozen=True)
class WaypointPredictorConfig:
    input_px: int = 32
    max_depth_m: float = 10.0
    hidden: int = 128
    layers: int = 2
    heads: int = 4
    dropout: float = 0.1
    nms_threshold: float | None = None  # None: the 5 strongest NMS peaks, whatever their height (ETPNav)
    heatmap: HeatmapConfig = field(default_factory=HeatmapConfig)

    def __post_init__(self):
        if self.input_px < 8 or self.input_px % 8:
            raise ConfigError(f"WaypointPredictorConfig.input_px must be a multiple of 8, >= 8, got {self.input_px}")
        if self.hidden % self.heads:
            raise ConfigError(f"WaypointPredictorConfig.hidden ({self.hidden}) must divide by heads ({self.heads})")
        if self.heatmap.angle_bins % NUM_VIEWS:
            raise ConfigError("WaypointPredictorConfig: heatmap angle_bins must be a multiple of 12")
        if self.max_depth_m <= 0 or self.layers < 0:
            raise ConfigError("WaypointPredictorConfig needs max_depth_m > 0 and layers >= 0")

    @property
    def bins_per_view(self) -> int:
        return self.heatmap.angle_bins // NUM_VIEWS

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> WaypointPredictorConfig:
        d = dict(d)
        d["heatmap"] = HeatmapConfig(**d.get("heatmap", {}))
        return cls(**d)


class NeighbourViewAttention(nn.Module):
    """One pre-norm block where each view attends to itself and its two neighbours."""

    def __init__(self, hidden: int, heads: int, dropout: float):
        super().__init__()
        self.norm1, self.norm2 = nn.LayerNorm(hidden), nn.LayerNorm(hidden)
        self.role = nn.Parameter(torch.zeros(3, hidden))  # view k-1 (right), k, k+1 (left)
        self.attn = nn.MultiheadAttention(hidden, heads, dropout=dropout, batch_first=True)
        self.ffn = nn.Sequential(nn.Linear(hidden, 2 * hidden), nn.GELU(), nn.Dropout(dropout),
                                 nn.Linear(2 * hidden, hidden))
        nn.init.normal_(self.role, std=0.02)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, v, d = x.shape
        h = self.norm1(x)
        # neighbours (B, V, 3, D): views k-1, k, k+1 (view k+1 looks 30 deg further left)
        nb = torch.stack([torch.roll(h, 1, dims=1), h, torch.roll(h, -1, dims=1)], dim=2) + self.role
        q = h.reshape(b * v, 1, d)
        kv = nb.reshape(b * v, 3, d)
        out, _ = self.attn(q, kv, kv, need_weights=False)
        x = x + out.reshape(b, v, d)
        return x + self.ffn(self.norm2(x))


class WaypointPredictor(nn.Module):
    """Depth panorama (B, 12, H, W) -> waypoint heatmap (B, 120, 12); see the module doc."""

    needs_observation = True

    def __init__(self, config: WaypointPredictorConfig | None = None):
        super().__init__()
        self.config = c = config or WaypointPredictorConfig()
        self.encoder = nn.Sequential(
            nn.Conv2d(1, 16, 5, stride=2, padding=2), nn.ReLU(),
            nn.Conv2d(16, 32, 3, stride=2, padding=1), nn.ReLU(),
            nn.Conv2d(32, 64, 3, stride=2, padding=1), nn.ReLU(),
            nn.Flatten(), nn.Linear(64 * (c.input_px // 8) ** 2, c.hidden), nn.ReLU())
        self.blocks = nn.ModuleList(NeighbourViewAttention(c.hidden, c.heads, c.dropout) for _ in range(c.layers))
        self.norm = nn.LayerNorm(c.hidden)
        self.head = nn.Linear(c.hidden, c.bins_per_view * c.heatmap.distance_bins)

    def forward(self, depth_m: torch.Tensor) -> torch.Tensor:
        c = self.config
        b, v, h, w = depth_m.shape
        if v != NUM_VIEWS:
            raise DgnavError(f"WaypointPredictor expects {NUM_VIEWS} views, got {v}")
        x = depth_m.reshape(b * v, 1, h, w).float()
        if h != c.input_px or w != c.input_px:
            x = F.adaptive_avg_pool2d(x, c.input_px)
        x = x.clamp(0, c.max_depth_m) / c.max_depth_m
        x = self.encoder(x).reshape(b, v, c.hidden)  # (B, V, D)
        for block in self.blocks:
            x = block(x)
        logits = self.head(self.norm(x))  # (B, V, bins_per_view * distance_bins)
        heat = logits.reshape(b, v * c.bins_per_view, c.heatmap.distance_bins)  # (B, 120, 12)
        return torch.roll(heat, -(c.bins_per_view // 2), dims=1)

    @torch.inference_mode()
    def predict_heatmap(self, depth_m) -> np.ndarray:
        """Heatmaps (B, 120, 12) for a numpy batch (B, 12, H, W) or one panorama (12, H, W)."""
        d = torch.as_tensor(np.asarray(depth_m, np.float32), device=module_device(self))
        single = d.dim() == 3
        was_training = self.training
        if was_training:  # a frozen predictor is already in eval mode (see ViewEncoder.encode)
            self.eval()
        heat = self(d[None] if single else d).cpu().numpy()
        if was_training:
            self.train()
        return heat[0] if single else heat

    def candidates(self, position=None, heading_rad: float = 0.0, observation=None) -> tuple[np.ndarray, np.ndarray]:
        """Waypoint source interface: relative angles (rad) and distances (m) from ``observation['depth']``."""
        if observation is None or "depth" not in observation:
            raise DgnavError("WaypointPredictor.candidates needs the observation's depth panorama")
        heat = self.predict_heatmap(observation["depth"])
        peaks = circular_nms(heat, self.config.heatmap, threshold=self.config.nms_threshold)
        return peaks_to_polar(peaks, self.config.heatmap)


def load_predictor(path: str | Path, device="cpu") -> WaypointPredictor:
    """Rebuild a predictor from a checkpoint written by :mod:`dgnav.train.waypoints`, on ``device``
    (a :mod:`dgnav.devices` setting)."""
    from dgnav.checkpoint import load_checkpoint, model_config

    device = resolve_device(device)
    ckpt = load_checkpoint(path, kind="waypoint_predictor", map_location=device)
    config = WaypointPredictorConfig.from_dict(model_config(ckpt, WaypointPredictorConfig, path))
    model = WaypointPredictor(config).to(device)
    model.load_state_dict(ckpt["model"])
    return model.eval()
