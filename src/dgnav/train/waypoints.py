"""Train the waypoint predictor on (depth panorama, heatmap) pairs; evaluate on unseen scenes.

Loss: MSE between predicted and ground-truth heatmaps (DESIGN.md 2.5). Adam, cosine learning
rate decay over ``epochs``. After every epoch the run folder gets ``last.pt`` (a
self-describing checkpoint with optimizer and RNG states) and ``history.json``; a run that is
killed resumes from ``last.pt`` at the next epoch. The final model is ``predictor.pt``.
Validation metrics (:func:`~dgnav.mapping.waypoint_data.heatmap_metrics`) are for reporting
only: no epoch is selected on them.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from tqdm.auto import tqdm

from dgnav.errors import ConfigError, DgnavError
from dgnav.io import json_safe, write_json
from dgnav.mapping.heatmap import HeatmapConfig
from dgnav.mapping.waypoint_data import heatmap_metrics, load_pairs
from dgnav.mapping.waypoints import WaypointPredictor, WaypointPredictorConfig
from dgnav.train.checkpoint import load_checkpoint, restore_rng, rng_state, save_checkpoint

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
        epochs = {"smoke": 2, "quick": 30, "full": 40}
        if profile not in epochs:
            raise ConfigError(f"unknown profile {profile!r}")
        return cls(**{"epochs": epochs[profile], **overrides})

    def to_dict(self) -> dict:
        return asdict(self)


def predict_heatmaps(model: WaypointPredictor, depth: np.ndarray, batch_size: int = 128) -> np.ndarray:
    """Heatmaps (N, 120, 12) for depth panoramas (N, 12, P, P), in eval mode."""
    out = [model.predict_heatmap(depth[i:i + batch_size]) for i in range(0, len(depth), batch_size)]
    hc = model.config.heatmap
    return np.concatenate(out) if out else np.zeros((0, hc.angle_bins, hc.distance_bins), np.float32)


def evaluate_predictor(model: WaypointPredictor, pairs: dict, batch_size: int = 128) -> dict[str, float]:
    """Loss and waypoint metrics of ``model`` on a pair set."""
    heats = predict_heatmaps(model, pairs["depth"], batch_size)
    mse = float(np.mean((heats - pairs["heatmap"].astype(np.float32)) ** 2))
    metrics = heatmap_metrics(heats, pairs["targets"], model.config.heatmap, model.config.nms_threshold)
    return {"mse": mse, **metrics}


def train_waypoint_predictor(train_pairs: str | Path, val_pairs: str | Path, out_dir: str | Path,
                             config: WaypointTrainConfig | None = None, progress: bool = True) -> dict:
    """Train (or resume) into ``out_dir``; returns the history with the final validation metrics."""
    cfg = config or WaypointTrainConfig()
    out_dir = Path(out_dir)
    train, val = load_pairs(train_pairs), load_pairs(val_pairs)
    if len(train["depth"]) == 0:
        raise DgnavError(f"{train_pairs}: no training pairs")
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    model = WaypointPredictor(cfg.model)
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=cfg.epochs)
    history, start = {"config": cfg.to_dict(), "epochs": []}, 0
    last = out_dir / "last.pt"
    if last.exists():
        ckpt = load_checkpoint(last, KIND)
        if ckpt["train_config"] != cfg.to_dict():
            raise ConfigError(f"{last}: written with another training config; use a new run folder or delete it")
        model.load_state_dict(ckpt["model"])
        opt.load_state_dict(ckpt["optimizer"])
        sched.load_state_dict(ckpt["scheduler"])
        restore_rng(ckpt["rng"], rng)
        history, start = ckpt["history"], ckpt["step"]
    depth = torch.from_numpy(train["depth"].astype(np.float32))
    heat = torch.from_numpy(train["heatmap"].astype(np.float32))
    n = len(depth)
    for epoch in range(start, cfg.epochs):
        model.train()
        order = rng.permutation(n)
        losses = []
        bar = tqdm(range(0, n, cfg.batch_size), desc=f"waypoints epoch {epoch + 1}/{cfg.epochs}",
                   disable=not progress, leave=False)
        for i in bar:
            idx = torch.from_numpy(order[i:i + cfg.batch_size])
            loss = F.mse_loss(model(depth[idx]), heat[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
            losses.append(loss.item())
            bar.set_postfix(loss=f"{np.mean(losses[-20:]):.3f}")
        sched.step()
        row = {"epoch": epoch + 1, "train_mse": float(np.mean(losses)),
               **{f"val_{k}": v for k, v in evaluate_predictor(model, val, cfg.eval_batch_size).items()}}
        history["epochs"].append(row)
        if progress:
            tqdm.write(f"epoch {epoch + 1}: train mse {row['train_mse']:.3f}, val mse {row['val_mse']:.3f}, "
                       f"matched {row['val_matched_frac_top5']:.3f} (top-5), error {row['val_error_m']:.3f} m")
        save_checkpoint(last, {"kind": KIND, "model": model.state_dict(), "model_config": cfg.model.to_dict(),
                               "train_config": cfg.to_dict(), "optimizer": opt.state_dict(),
                               "scheduler": sched.state_dict(), "step": epoch + 1, "rng": rng_state(rng),
                               "history": history})
        write_json(out_dir / "history.json", json_safe(history))
    final = load_checkpoint(last, KIND)
    save_checkpoint(out_dir / "predictor.pt", {k: final[k] for k in ("kind", "model", "model_config", "step")}
                    | {"history": history})
    return history


def oracle_metrics(pairs: str | Path, threshold: float = 5.0) -> dict[str, float]:
    """The ceiling: NMS on the ground-truth heatmaps themselves."""
    p = load_pairs(pairs)
    return heatmap_metrics(p["heatmap"].astype(np.float32), p["targets"], HeatmapConfig(), threshold)
