"""The view encoder: a small CNN over one RGB-D view, standing in for the paper's CLIP-ViT.

Input: rgb (B, P, P, 3) uint8 and depth (B, P, P) metres. Channels are rgb / 255 and
min(depth, ``max_depth_m``) / ``max_depth_m``; four stride-2 conv blocks (BatchNorm, ReLU)
and global average pooling give a feature f (B, ``feature_dim``).

Pretraining heads (on labels the simulator gives for free, :mod:`dgnav.data.view_labels`):
visible object categories (18, multi-label), colours of visible objects (11, multi-label) and
the room type the camera stands in (8 classes); loss = BCE + BCE + CE. After pretraining the
encoder is frozen and its features are cached per rendered view.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from dataclasses import asdict, dataclass

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from dgnav.devices import module_device, resolve_device
from dgnav.errors import ConfigError

N_CATEGORIES, N_COLORS, N_ROOMS = 18, 11, 8


@dataclass(frozen=True)
class ViewEncoderConfig:
    channels: tuple[int, ...] = (32, 64, 128, 256)
    feature_dim: int = 256
    max_depth_m: float = 10.0
    use_depth: bool = True

    def __post_init__(self):
        if not self.channels or min(self.channels) < 1 or self.feature_dim < 1:
            raise ConfigError("ViewEncoderConfig needs positive channels and feature_dim")
        if self.max_depth_m <= 0:
            raise ConfigError(f"ViewEncoderConfig.max_depth_m must be positive, got {self.max_depth_m}")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> ViewEncoderConfig:
        return cls(**{**d, "channels": tuple(d["channels"])})


class ViewEncoder(nn.Module):
    def __init__(self, config: ViewEncoderConfig | None = None):
        super().__init__()
        self.config = c = config or ViewEncoderConfig()
        layers, cin = [], 4 if c.use_depth else 3
        for cout in c.channels:
            layers += [nn.Conv2d(cin, cout, 3, stride=2, padding=1, bias=False), nn.BatchNorm2d(cout), nn.ReLU()]
            cin = cout
        self.cnn = nn.Sequential(*layers, nn.AdaptiveAvgPool2d(1), nn.Flatten())
        self.proj = nn.Linear(cin, c.feature_dim)
        self.category_head = nn.Linear(c.feature_dim, N_CATEGORIES)
        self.color_head = nn.Linear(c.feature_dim, N_COLORS)
        self.room_head = nn.Linear(c.feature_dim, N_ROOMS)

    def inputs(self, rgb: torch.Tensor, depth_m: torch.Tensor) -> torch.Tensor:
        """(B, P, P, 3) uint8 + (B, P, P) metres -> (B, C, P, P) float in [0, 1]."""
        x = rgb.float().permute(0, 3, 1, 2) / 255.0
        if self.config.use_depth:
            d = depth_m.float().clamp(0, self.config.max_depth_m)[:, None] / self.config.max_depth_m
            x = torch.cat([x, d], dim=1)
        return x

    def forward(self, rgb: torch.Tensor, depth_m: torch.Tensor) -> torch.Tensor:
        """View features (B, feature_dim)."""
        return F.relu(self.proj(self.cnn(self.inputs(rgb, depth_m))))

    def heads(self, features: torch.Tensor) -> dict[str, torch.Tensor]:
        return {"categories": self.category_head(features), "colors": self.color_head(features),
                "room": self.room_head(features)}

    @torch.inference_mode()
    def encode(self, rgb, depth_m, batch_size: int = 256) -> np.ndarray:
        """Frozen features (N, feature_dim) float32 for numpy views (N, P, P, 3) / (N, P, P)."""
        was, device = self.training, module_device(self)
        if was:  # a frozen encoder is already in eval mode: toggling walks every submodule twice per call
            self.eval()
        out = [self(torch.as_tensor(np.asarray(rgb[i:i + batch_size]), device=device),
                    torch.as_tensor(np.asarray(depth_m[i:i + batch_size], np.float32), device=device)).cpu().numpy()
               for i in range(0, len(rgb), batch_size)]
        if was:
            self.train()
        return np.concatenate(out) if out else np.zeros((0, self.config.feature_dim), np.float32)


class EncodeMemo:
    """A frozen :class:`ViewEncoder`'s :meth:`~ViewEncoder.encode` that remembers its last ``size``
    answers, keyed by the SHA-1 of the views' bytes: the same panorama (a Stage A path's second
    rollout repeats its first until it deviates, :class:`dgnav.sim.env.NavEnv`'s ``panorama_cache``)
    is encoded once. Returns copies, equal to what the encoder gives (it is deterministic)."""

    def __init__(self, encoder: ViewEncoder, size: int = 64):
        self.encoder, self.size = encoder, size
        self._memo: OrderedDict[bytes, np.ndarray] = OrderedDict()
        self.hits = 0

    def encode(self, rgb, depth_m) -> np.ndarray:
        rgb, depth_m = np.ascontiguousarray(rgb), np.ascontiguousarray(depth_m, np.float32)
        key = hashlib.sha1(rgb.tobytes() + depth_m.tobytes()).digest() + repr((rgb.shape, depth_m.shape)).encode()
        features = self._memo.get(key)
        if features is not None:
            self.hits += 1
            self._memo.move_to_end(key)
            return features.copy()
        features = self.encoder.encode(rgb, depth_m)
        if self.size:
            self._memo[key] = features.copy()
            if len(self._memo) > self.size:
                self._memo.popitem(last=False)
        return features


def pretraining_loss(outputs: dict[str, torch.Tensor], categories, colors, room) -> torch.Tensor:
    return (F.binary_cross_entropy_with_logits(outputs["categories"], categories.float())
            + F.binary_cross_entropy_with_logits(outputs["colors"], colors.float())
            + F.cross_entropy(outputs["room"], room.long()))


def load_view_encoder(path, device="cpu") -> ViewEncoder:
    """A frozen encoder rebuilt from a checkpoint written by :mod:`dgnav.train.view_encoder`, on
    ``device`` (a :mod:`dgnav.devices` setting)."""
    from dgnav.checkpoint import load_checkpoint, model_config

    device = resolve_device(device)
    ckpt = load_checkpoint(path, "view_encoder", map_location=device)
    model = ViewEncoder(ViewEncoderConfig.from_dict(model_config(ckpt, ViewEncoderConfig, path))).to(device)
    model.load_state_dict(ckpt["model"])
    for p in model.parameters():
        p.requires_grad_(False)
    return model.eval()
