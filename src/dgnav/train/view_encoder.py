"""Pretrain the view encoder on simulator labels; report its accuracy on unseen scenes.

Labels and views come from :mod:`dgnav.data.view_labels`; the loss is
:func:`~dgnav.model.view_encoder.pretraining_loss`; training runs through the resumable loop
of :mod:`dgnav.train.loop` (``last.pt`` after each epoch; final ``view_encoder.pt``).

Reported on a view set (no epoch is selected on it): room-type accuracy; for categories and
colours, per-label accuracy, F1 of the positive labels (micro-averaged) and exact-set
accuracy, each at probability 0.5, and the mean over labels of the average precision (``_map``,
threshold-free: how well the scores rank the views that show a label; its chance level is the
label's prevalence, ``_map_chance``); plus the majority-class baselines of the same set.

The encoder trains on ``device`` (:mod:`dgnav.devices`); the views stay on the CPU and each batch
is moved there. Under ``torchrun`` each rank encodes its share of a view set and every rank
scores them all (:mod:`dgnav.train.distributed`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch

from dgnav.data.view_labels import load_views
from dgnav.devices import module_device, resolve_device
from dgnav.errors import ConfigError, DgnavError
from dgnav.model.view_encoder import ViewEncoder, ViewEncoderConfig, pretraining_loss
from dgnav.profiles import get_profile
from dgnav.train import distributed
from dgnav.train.loop import FitSpec, fit

KIND = "view_encoder"


@dataclass(frozen=True)
class ViewTrainConfig:
    epochs: int = 12
    batch_size: int = 64
    lr: float = 1e-3
    weight_decay: float = 1e-4
    seed: int = 0
    model: ViewEncoderConfig = field(default_factory=ViewEncoderConfig)

    def __post_init__(self):
        if self.epochs < 1 or self.batch_size < 1 or not self.lr > 0:
            raise ConfigError("ViewTrainConfig needs epochs >= 1, batch_size >= 1 and lr > 0")

    @classmethod
    def for_profile(cls, profile: str, **overrides) -> ViewTrainConfig:
        """The profile's epochs (:mod:`dgnav.profiles`), with ``overrides``."""
        return cls(**{"epochs": get_profile(profile).view_encoder_epochs, **overrides})

    def to_dict(self) -> dict:
        return asdict(self)


def average_precision(score: np.ndarray, true: np.ndarray) -> float:
    """AP of one label: the mean, over the views that show it, of the precision among the views
    scored at least as high (ties broken by order); nan if no view shows it."""
    true = np.asarray(true, bool)[np.argsort(-np.asarray(score), kind="stable")]
    if not true.any():
        return float("nan")
    hits = np.cumsum(true)
    return float(np.mean(hits[true] / (np.flatnonzero(true) + 1)))


def _multilabel(logits: np.ndarray, true: np.ndarray, name: str) -> dict[str, float]:
    pred = logits > 0
    tp = float(np.sum(pred & true))
    f1 = 2 * tp / max(float(pred.sum() + true.sum()), 1.0)
    shown = true.any(0)  # labels no view of the set shows have no AP
    aps = [average_precision(logits[:, j], true[:, j]) for j in np.flatnonzero(shown)]
    return {f"{name}_label_acc": float(np.mean(pred == true)), f"{name}_f1": f1,
            f"{name}_exact": float(np.mean(np.all(pred == true, axis=1))),
            f"{name}_map": float(np.mean(aps)) if aps else float("nan"),
            f"{name}_map_chance": float(np.mean(true[:, shown].mean(0))) if aps else float("nan")}


def evaluate_view_encoder(model: ViewEncoder, views: dict, batch_size: int = 256) -> dict[str, float]:
    model.eval()
    device = module_device(model)
    outs = {"categories": [], "colors": [], "room": []}
    share = distributed.shard_range(len(views["room"]))  # under torchrun: this rank's views
    with torch.no_grad():
        for i in range(share.start, share.stop, batch_size):
            j = min(i + batch_size, share.stop)
            o = model.heads(model(torch.from_numpy(views["rgb"][i:j]).to(device),
                                  torch.from_numpy(views["depth"][i:j].astype(np.float32)).to(device)))
            for k in outs:
                outs[k].append(o[k].cpu().numpy())
    out = distributed.gathered(outs)
    room = views["room"].astype(int)
    metrics = {"room_acc": float(np.mean(out["room"].argmax(1) == room)),
               "room_majority": float(np.bincount(room).max() / len(room))}
    for name in ("categories", "colors"):
        true = views[name].astype(bool)
        metrics |= _multilabel(out[name], true, name)
        metrics[f"{name}_label_acc_all_negative"] = float(np.mean(~true))
    return metrics


def train_view_encoder(train_views: str | Path, val_views: str | Path, out_dir: str | Path,
                       config: ViewTrainConfig | None = None, progress: bool = True, device="cpu",
                       precision: str = "fp32") -> dict:
    """Pretrain (or resume) into ``out_dir`` on ``device`` (a :mod:`dgnav.devices` setting;
    ``precision`` "bf16" autocasts on CUDA); returns the history with per-epoch validation metrics."""
    cfg = config or ViewTrainConfig()
    device = resolve_device(device)
    train, val = load_views(train_views), load_views(val_views)
    if len(train["room"]) == 0:
        raise DgnavError(f"{train_views}: no labelled views")
    torch.manual_seed(cfg.seed)
    model = ViewEncoder(cfg.model).to(device)
    rgb, depth = torch.from_numpy(train["rgb"]), torch.from_numpy(train["depth"].astype(np.float32))
    cats, cols = torch.from_numpy(train["categories"]), torch.from_numpy(train["colors"])
    room = torch.from_numpy(train["room"].astype(np.int64))

    def batch_loss(idx):
        return pretraining_loss(model.heads(model(rgb[idx].to(device), depth[idx].to(device))), cats[idx].to(device),
                                cols[idx].to(device), room[idx].to(device))

    data = {"train": str(train["meta"]), "val": str(val["meta"])}  # what the views were made from
    spec = FitSpec(KIND, cfg.model.to_dict(), cfg.to_dict() | {"data": data}, cfg.epochs, cfg.batch_size, cfg.lr,
                   cfg.weight_decay, cfg.seed, "view_encoder.pt", unused_parameters=False)
    return fit(model, len(room), batch_loss,
               lambda: {f"val_{k}": v for k, v in evaluate_view_encoder(model, val).items()}, out_dir, spec, progress,
               summary=lambda r: (f"val room acc {r['val_room_acc']:.3f}, category F1 {r['val_categories_f1']:.3f} "
                                  f"mAP {r['val_categories_map']:.3f}, colour F1 {r['val_colors_f1']:.3f} "
                                  f"mAP {r['val_colors_map']:.3f}"), precision=precision)
