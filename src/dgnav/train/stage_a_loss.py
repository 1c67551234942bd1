"""The Stage A objective (docs/design.md 2.4b): cross-entropy with the teacher's choice (STOP or a
ghost) at every recorded step of a batch, plus the terms of the options that are on.

With ``PlannerConfig.sub_instruction_pointer`` the loss adds ``pointer_weight`` x
:func:`~dgnav.model.sub_instruction.pointer_loss` at the steps whose instruction has known
sub-instructions (the generated paraphrases) and whose agent position was recorded.

With ``return_weight`` w != 1 a train step whose teacher label goes back to a frontier left at an
earlier step (:attr:`~dgnav.model.batch.StepRecord.goes_back`) weighs w in the cross-entropy
(:func:`~dgnav.train.teacher_targets.return_weighted_loss`); ours, not the paper's. Validation loss stays unweighted.

With ``soft_target_m`` tau > 0 (ours, not the paper's) a train step's target is not only the
teacher's ghost: every ghost g gets exp(-(d_g - d_min) / tau), normalised, where d_g is its
geodesic distance to the goal (:mod:`dgnav.train.goal_distances`), so a ghost nearly as good as
the teacher's earns part of the credit and the planner learns how far worse each other one is
(:mod:`dgnav.train.teacher_targets`). STOP steps keep their one-hot target.
The validation loss stays the cross-entropy with the teacher's choice.

With ``PlannerConfig.goal_head`` (ours) the loss adds ``goal_weight`` x
:func:`~dgnav.model.goal_head.goal_loss`, the Huber loss of the predicted goal against the goal's
true place in the agent's frame; validation also reports the mean error of that prediction (m).

With ``PlannerConfig.path_matching`` (ours) the loss adds ``match_weight`` x
:func:`~dgnav.model.path_matching.match_loss` over each batch's routes and their candidate
instructions (:meth:`~dgnav.train.step_samples.StepSamples.match_batch`); validation also reports
how well the own instruction wins (:func:`~dgnav.train.step_metrics.evaluate_matching`).
With ``PlannerConfig.route_alignment`` (ours) it adds ``align_weight`` x
:func:`~dgnav.model.route_alignment.alignment_loss` over :data:`~dgnav.model.route_alignment.ALIGN_ROUTES`
whole train routes an update (:meth:`~dgnav.train.step_samples.StepSamples.align_batch`), and
validation reports ``val_align_accuracy`` (:func:`~dgnav.train.step_metrics.evaluate_alignment`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import torch
import torch.nn.functional as F

from dgnav.model.goal_head import goal_loss
from dgnav.model.path_matching import match_loss
from dgnav.model.policy import DGNavPlanner
from dgnav.model.route_alignment import ALIGN_ROUTES, alignment_loss
from dgnav.model.sub_instruction import pointer_loss
from dgnav.train.step_samples import StepSamples
from dgnav.train.teacher_targets import return_weighted_loss, soft_target_loss, soft_teacher_targets

if TYPE_CHECKING:
    from dgnav.train.planner import PlannerTrainConfig


class StageALoss:
    """``loss(unit_ids, epoch)``: the scalar training loss of the train units ``unit_ids``."""

    def __init__(self, model: DGNavPlanner, train: StepSamples, config: PlannerTrainConfig):
        self.model, self.train, self.config = model, train, config
        self.routes = train.route_rollouts() if model.aligner is not None and config.align_weight > 0 else []

    def __call__(self, unit_ids, epoch: int) -> torch.Tensor:
        model, train, cfg, routes = self.model, self.train, self.config, self.routes
        idx = train.unit_steps(unit_ids)
        inputs, labels = train.batch(idx)
        out = model(inputs)
        if cfg.soft_target_m > 0:
            targets = soft_teacher_targets(inputs.node_type.cpu(), labels.cpu(), train.ghost_goal_m(idx),
                                           cfg.soft_target_m).to(labels.device)  # built step by step on the CPU
            loss = soft_target_loss(out["logits"], targets)
        elif cfg.return_weight == 1.0:
            loss = F.cross_entropy(out["logits"], labels)
        else:  # only then are the steps that go back looked up
            loss = return_weighted_loss(out["logits"], labels, train.goes_back(idx), cfg.return_weight)
        if "pointer_logits" in out:
            loss = loss + cfg.pointer_weight * pointer_loss(out["pointer_logits"], train.pointer_targets(idx))
        if "goal_xy" in out:
            loss = loss + cfg.goal_weight * goal_loss(out["goal_xy"], train.goal_offsets(idx))
        if model.matcher is not None:  # a second forward: routes x candidate instructions
            match_inputs, valid = train.match_batch(idx)
            match_logits = model(match_inputs)["match_logits"].view(valid.shape)  # (R, C)
            loss = loss + cfg.match_weight * match_loss(match_logits, valid)
        if routes:  # whole routes drawn from (seed, epoch, batch) alone, so resumable
            rng = np.random.default_rng([cfg.seed, epoch, int(unit_ids[0])])
            pick = rng.choice(len(routes), min(ALIGN_ROUTES, len(routes)), replace=False)
            align_inputs, same = train.align_batch([routes[k] for k in pick])
            loss = loss + cfg.align_weight * alignment_loss(model.alignment_logits(align_inputs), same)
        return loss
