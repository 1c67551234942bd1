"""A planner's metrics on recorded steps (Stage A's validation rollouts, or any
:class:`~dgnav.train.step_samples.StepSamples`), in eval mode: the loss and agreement with the
teacher's choices."""

from __future__ import annotations

import torch
import torch.nn.functional as F

from dgnav.model.policy import DGNavPlanner
from dgnav.train.step_samples import StepSamples


@torch.no_grad()
def evaluate_steps(model: DGNavPlanner, samples: StepSamples, batch_size: int = 128) -> dict[str, float]:
    """Loss and teacher agreement (argmax == label) over all samples, in eval mode."""
    was = model.training
    model.eval()
    losses, correct, stop_correct, stops = [], 0, 0, 0
    for i in range(0, len(samples), batch_size):
        idx = range(i, min(i + batch_size, len(samples)))
        inputs, labels = samples.batch(idx)
        logits = model(inputs)["logits"]
        losses.append(float(F.cross_entropy(logits, labels, reduction="sum")))
        pred = logits.argmax(-1)
        correct += int((pred == labels).sum())
        stops += int((labels == 0).sum())
        stop_correct += int(((pred == 0) & (labels == 0)).sum())
    model.train(was)
    return {"loss": sum(losses) / len(samples), "accuracy": correct / len(samples),
            "stop_recall": stop_correct / max(stops, 1), "steps": len(samples)}
