"""A planner's metrics on recorded steps (Stage A's validation rollouts, or any
:class:`~dgnav.train.step_samples.StepSamples`), in eval mode: the loss and agreement with the
teacher's choices. Under ``torchrun`` each rank runs the planner on its share of the steps and
every rank reports the metrics over all of them (:mod:`dgnav.train.distributed`)."""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from dgnav.model.policy import DGNavPlanner
from dgnav.train import distributed
from dgnav.train.step_samples import StepSamples


@torch.no_grad()
def evaluate_steps(model: DGNavPlanner, samples: StepSamples, batch_size: int = 128) -> dict[str, float]:
    """Loss and teacher agreement (argmax == label) over all samples, in eval mode."""
    was = model.training
    model.eval()
    share = distributed.shard_range(len(samples))
    parts = {"loss_sum": [], "pred": [], "label": []}  # per batch: its summed loss, (B,) choices and labels
    for i in range(share.start, share.stop, batch_size):
        inputs, labels = samples.batch(range(i, min(i + batch_size, share.stop)))
        logits = model(inputs)["logits"]
        parts["loss_sum"].append(np.array([float(F.cross_entropy(logits, labels, reduction="sum"))]))
        parts["pred"].append(logits.argmax(-1).cpu().numpy())
        parts["label"].append(labels.cpu().numpy())
    model.train(was)
    out = distributed.gathered(parts)
    pred, labels, n = out["pred"], out["label"], len(samples)
    stops = labels == 0
    return {"loss": sum(out["loss_sum"].tolist()) / n, "accuracy": int((pred == labels).sum()) / n,
            "stop_recall": int((pred[stops] == 0).sum()) / max(int(stops.sum()), 1), "steps": n}
