"""Train the waypoint predictor on (depth panorama, heatmap) pairs; evaluate on unseen scenes.

Loss: MSE between predicted and ground-truth heatmaps (docs/design.md 2.5), through the resumable
loop of :mod:`dgnav.train.loop` (Adam, cosine decay, ``last.pt`` after every epoch). The
final model is ``predictor.pt``.
Validation metrics (:func:`~dgnav.mapping.waypoint_data.heatmap_metrics`) are for reporting
only: no epoch is selected on them. The predictor trains on ``device`` (:mod:`dgnav.devices`);
the pairs stay on the CPU and each batch is moved there.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from dgnav.devices import resolve_device
from dgnav.errors import ConfigError, DgnavError
from dgnav.mapping.heatmap import HeatmapConfig
from dgnav.mapping.waypoint_data import heatmap_metrics, load_pairs
from dgnav.mapping.waypoints import WaypointPredictor, WaypointPredictorConfig
from dgnav.profiles import get_profile
from dgnav.train import distributed
from dgnav.train.loop import FitSpec, fit

KIND = "waypoint_predictor"


@dataclass(frozen=True)
class WaypointTrainConfig:
    epochs: int = 30
    batch_size: int = 32
    lr: float = 1e-3
    weight_decay: float = 1e-4
    seed: int = 0
    eval_batch_size: int = 128
    model: WaypointPredictorConfig = field(default_factory=WaypointPredictorConfig)

    def __post_init__(self):
        if self.epochs < 1 or self.batch_size < 1 or self.eval_batch_size < 1:
            raise ConfigError("WaypointTrainConfig needs epochs, batch_size and eval_batch_size >= 1")
        if not self.lr > 0 or self.weight_decay < 0:
            raise ConfigError("WaypointTrainConfig needs lr > 0 and weight_decay >= 0")

    @classmethod
    def for_profile(cls, profile: str, **overrides) -> WaypointTrainConfig:
        """The profile's epochs (:mod:`dgnav.profiles`), with ``overrides``."""
        return cls(**{"epochs": get_profile(profile).waypoint_epochs, **overrides})

    def to_dict(self) -> dict:
        return asdict(self)


def predict_heatmaps(model: WaypointPredictor, depth: np.ndarray, batch_size: int = 128) -> np.ndarray:
    """Heatmaps (N, 120, 12) for depth panoramas (N, 12, P, P), in eval mode."""
    out = [model.predict_heatmap(depth[i:i + batch_size]) for i in range(0, len(depth), batch_size)]
    hc = model.config.heatmap
    return np.concatenate(out) if out else np.zeros((0, hc.angle_bins, hc.distance_bins), np.float32)


def evaluate_predictor(model: WaypointPredictor, pairs: dict, batch_size: int = 128) -> dict[str, float]:
    """Loss and waypoint metrics of ``model`` on a pair set (under ``torchrun`` each rank predicts
    its share of the pairs, and every rank scores them all: :mod:`dgnav.train.distributed`)."""
    share = distributed.shard_range(len(pairs["depth"]))
    heats = distributed.gathered({"heat": [predict_heatmaps(model, pairs["depth"][share.start:share.stop],
                                                            batch_size)]})["heat"]
    mse = float(np.mean((heats - pairs["heatmap"].astype(np.float32)) ** 2))
    metrics = heatmap_metrics(heats, pairs["targets"], model.config.heatmap, model.config.nms_threshold)
    return {"mse": mse, **metrics}


def train_waypoint_predictor(train_pairs: str | Path, val_pairs: str | Path, out_dir: str | Path,
                             config: WaypointTrainConfig | None = None, progress: bool = True, device="cpu",
                             precision: str = "fp32") -> dict:
    """Train (or resume) into ``out_dir`` on ``device`` (a :mod:`dgnav.devices` setting; ``precision``
    "bf16" autocasts on CUDA); returns the history with per-epoch validation metrics."""
    cfg = config or WaypointTrainConfig()
    device = resolve_device(device)
    train, val = load_pairs(train_pairs), load_pairs(val_pairs)
    if len(train["depth"]) == 0:
        raise DgnavError(f"{train_pairs}: no training pairs")
    torch.manual_seed(cfg.seed)
    model = WaypointPredictor(cfg.model).to(device)
    depth = torch.from_numpy(train["depth"].astype(np.float32))
    heat = torch.from_numpy(train["heatmap"].astype(np.float32))
    data = {"train": str(train["meta"]), "val": str(val["meta"])}  # what the pairs were made from
    spec = FitSpec(KIND, cfg.model.to_dict(), cfg.to_dict() | {"data": data}, cfg.epochs, cfg.batch_size, cfg.lr,
                   cfg.weight_decay, cfg.seed, "predictor.pt", unused_parameters=False)
    return fit(model, len(depth), lambda idx: F.mse_loss(model(depth[idx].to(device)), heat[idx].to(device)),
               lambda: {f"val_{k}": v for k, v in evaluate_predictor(model, val, cfg.eval_batch_size).items()},
               out_dir, spec, progress,
               summary=lambda r: (f"val mse {r['val_mse']:.3f}, matched {r['val_matched_frac_top5']:.3f} (top-5), "
                                  f"error {r['val_error_m']:.3f} m"), precision=precision)


def oracle_metrics(pairs: str | Path, threshold: float = 5.0) -> dict[str, float]:
    """The ceiling: NMS on the ground-truth heatmaps themselves."""
    p = load_pairs(pairs)
    return heatmap_metrics(p["heatmap"].astype(np.float32), p["targets"], HeatmapConfig(), threshold)
