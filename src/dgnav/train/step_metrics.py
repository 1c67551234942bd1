"""A planner's metrics on recorded steps (Stage A's validation rollouts, or any
:class:`~dgnav.train.step_samples.StepSamples`), in eval mode: the loss and agreement with the
teacher's choices, and for a planner with instruction-path matching or instruction-route alignment
how well it tells a route's instruction from the others (:mod:`dgnav.model.path_matching`,
:mod:`dgnav.model.route_alignment`)."""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from dgnav.model.goal_head import goal_error_m
from dgnav.model.path_matching import MATCH_ROUTES, match_accuracy
from dgnav.model.policy import DGNavPlanner
from dgnav.model.route_alignment import alignment_accuracy
from dgnav.train.step_samples import StepSamples


@torch.no_grad()
def evaluate_steps(model: DGNavPlanner, samples: StepSamples, batch_size: int = 128) -> dict[str, float]:
    """Loss and teacher agreement (argmax == label) over all samples, in eval mode; with a goal
    head and known goals, also the mean error of its predicted goal (m)."""
    was = model.training
    model.eval()
    losses, correct, stop_correct, stops, goal_errors = [], 0, 0, 0, []
    for i in range(0, len(samples), batch_size):
        idx = range(i, min(i + batch_size, len(samples)))
        inputs, labels = samples.batch(idx)
        out = model(inputs)
        logits = out["logits"]
        if "goal_xy" in out:
            goal_errors.append(goal_error_m(out["goal_xy"], samples.goal_offsets(idx)))
        losses.append(float(F.cross_entropy(logits, labels, reduction="sum")))
        pred = logits.argmax(-1)
        correct += int((pred == labels).sum())
        stops += int((labels == 0).sum())
        stop_correct += int(((pred == 0) & (labels == 0)).sum())
    model.train(was)
    row = {"loss": sum(losses) / len(samples), "accuracy": correct / len(samples),
           "stop_recall": stop_correct / max(stops, 1), "steps": len(samples)}
    errors = torch.cat(goal_errors) if goal_errors else torch.zeros(0)
    row |= {"goal_error_m": float(errors.mean())} if len(errors) else {}
    if model.matcher is not None and samples.mirror_options is not None:
        row |= evaluate_matching(model, samples)
    if model.aligner is not None:
        row |= evaluate_alignment(model, samples)
    return row


@torch.no_grad()
def evaluate_matching(model: DGNavPlanner, samples: StepSamples) -> dict[str, float]:
    """Instruction-path matching on held-out rollouts, in eval mode, in groups of
    :data:`MATCH_ROUTES` rollouts in a fixed shuffled order (so a group seldom holds one path twice):
    how often a route's own instruction scores highest among all its candidates
    (``match_accuracy``), above its own left-right swap (``match_side_accuracy``), and above the
    other rollouts' instructions (``match_other_accuracy``)."""
    was = model.training
    model.eval()
    order = np.random.default_rng(0).permutation(len(samples.rollouts))
    counts = {"": [0, 0], "side": [0, 0], "other": [0, 0]}  # [wins, rows]
    for a in range(0, len(order), MATCH_ROUTES):
        inputs, valid = samples.match_batch(samples.rollout_steps(order[a:a + MATCH_ROUTES]))
        logits = model(inputs)["match_logits"].view(valid.shape)  # (R, C)
        side, other = valid.clone(), valid.clone()
        side[:, 2:], other[:, 1] = False, False  # own + swap; own + others
        for key, v in (("", valid), ("side", side), ("other", other)):
            w, n = match_accuracy(logits, v)
            counts[key][0] += w
            counts[key][1] += n
    model.train(was)
    return {f"match_{k + '_' if k else ''}accuracy": w / max(n, 1) for k, (w, n) in counts.items()}


ALIGN_GROUP = 8  # held-out routes scored together: chance is 1 / 8 where their paths differ


@torch.no_grad()
def evaluate_alignment(model: DGNavPlanner, samples: StepSamples) -> dict[str, float]:
    """Instruction-route alignment (:mod:`dgnav.model.route_alignment`) on held-out whole routes, in
    eval mode, in groups of :data:`ALIGN_GROUP` in a fixed shuffled order: how often a route's own
    instruction scores highest among the group's of other paths (``align_accuracy``)."""
    was = model.training
    model.eval()
    routes = samples.route_rollouts()
    order = [routes[k] for k in np.random.default_rng(0).permutation(len(routes))]
    wins = rows = 0
    for a in range(0, len(order), ALIGN_GROUP):
        if len(order) - a < 2:  # a route alone cannot be told from others
            break
        inputs, same = samples.align_batch(order[a:a + ALIGN_GROUP])
        w, n = alignment_accuracy(model.alignment_logits(inputs), same)
        wins, rows = wins + w, rows + n
    model.train(was)
    return {"align_accuracy": wins / max(rows, 1)}
