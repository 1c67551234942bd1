"""The Stage A objective (docs/design.md 2.4b): cross-entropy with the teacher's choice (STOP or a
ghost) at every recorded step of a batch, plus the sub-instruction pointer's term when it is on.

With ``PlannerConfig.sub_instruction_pointer`` the loss adds ``pointer_weight`` x
:func:`~dgnav.model.sub_instruction.pointer_loss` at the steps whose instruction has known
sub-instructions (the generated paraphrases) and whose agent position was recorded.

Under ``torchrun`` each term's mean is scaled by the rank's share of the global batch's steps
(:func:`~dgnav.train.distributed.share_factors`), so DDP's average over the ranks is the mean over
all the batch's steps, as in one process.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch
import torch.nn.functional as F

from dgnav.model.policy import DGNavPlanner
from dgnav.model.sub_instruction import pointer_loss
from dgnav.train import distributed
from dgnav.train.step_samples import StepSamples

if TYPE_CHECKING:
    from dgnav.train.stage_a_training import PlannerTrainConfig


class StageALoss:
    """``loss(unit_ids)``: the scalar training loss of the train units ``unit_ids``."""

    def __init__(self, model: DGNavPlanner, train: StepSamples, config: PlannerTrainConfig):
        self.model, self.train, self.config = model, train, config

    def __call__(self, unit_ids) -> torch.Tensor:
        model, train, cfg = self.model, self.train, self.config
        idx = train.unit_steps(unit_ids)
        inputs, labels = train.batch(idx)
        out = model(inputs)
        spans = train.pointer_targets(idx) if "pointer_logits" in out else None
        # under torchrun each rank's means weighed by its share of the global batch's steps
        steps, pointed = distributed.share_factors([len(labels), 0 if spans is None else int((spans[:, 0] >= 0).sum())])
        loss = _scaled(F.cross_entropy(out["logits"], labels), steps)
        if spans is not None:
            loss = loss + cfg.pointer_weight * _scaled(pointer_loss(out["pointer_logits"], spans), pointed)
        return loss


def _scaled(loss: torch.Tensor, factor: float) -> torch.Tensor:
    return loss if factor == 1.0 else loss * factor
