"""Instruction-route alignment alone, before Stage A (``PlannerTrainConfig.align_pretrain_updates``).

Trained jointly with the actions, the alignment (:mod:`dgnav.model.route_alignment`) takes the
shared encoders away from the action task (docs/findings.md). Here it comes first, as a
pretraining stage: :func:`pretrain_alignment` trains the planner on the alignment loss alone, with
its own AdamW, over :data:`~dgnav.model.route_alignment.ALIGN_ROUTES` whole train routes an update
(each pass over the routes draws each rollout's instruction anew), and Stage A then starts from
the aligned weights. Every draw depends on the seed alone, so the stage is reproducible.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch
from tqdm.auto import tqdm

from dgnav.errors import ConfigError, DgnavError
from dgnav.model.policy import DGNavPlanner
from dgnav.model.route_alignment import ALIGN_ROUTES, alignment_loss
from dgnav.train.step_samples import StepSamples


def pretrain_alignment(model: DGNavPlanner, train: StepSamples, updates: int, lr: float, seed: int = 0,
                       grad_clip: float = 1.0, weight_decay: float = 0.01, progress: bool = True,
                       every: int = 0, report: Callable[[int, float], None] | None = None) -> list[float]:
    """``updates`` steps of the alignment loss alone, in place; returns the losses. ``report(u,
    mean loss of the last `every`)`` is called every ``every`` updates (0 = never). The
    instructions drawn during it use the seed stream ``seed + 1``; Stage A draws its own per epoch."""
    if model.aligner is None:
        raise ConfigError("alignment pretraining needs PlannerConfig.route_alignment")
    routes = train.route_rollouts()
    if len(routes) < 2:
        raise ConfigError(f"alignment pretraining needs at least 2 whole train routes, got {len(routes)}")
    params = [p for p in model.parameters() if p.requires_grad]
    opt = torch.optim.AdamW(params, lr=lr, weight_decay=weight_decay)
    rng = np.random.default_rng([seed, 7])
    passes, order, losses = 0, np.zeros(0, int), []
    model.train()
    size = min(ALIGN_ROUTES, len(routes))
    for u in tqdm(range(1, updates + 1), desc="alignment pretraining", disable=not progress):
        if len(order) < size:  # a new pass: instructions drawn anew, a new order
            train.draw_instructions(seed + 1, passes)
            order, passes = rng.permutation(len(routes)), passes + 1
        pick, order = order[:size], order[size:]
        inputs, same = train.align_batch([routes[k] for k in pick])
        loss = alignment_loss(model.alignment_logits(inputs), same)
        if not torch.isfinite(loss):
            raise DgnavError(f"non-finite alignment loss at pretraining update {u} "
                             f"({train.describe(train.rollout_steps([routes[k] for k in pick]))})")
        opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(params, grad_clip)
        opt.step()
        losses.append(float(loss.detach()))
        if every and report is not None and u % every == 0:
            report(u, float(np.mean(losses[-every:])))
    return losses
