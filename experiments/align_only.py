"""Can the planner's own encoders align an instruction with its route, dual-encoder style?

    python experiments/align_only.py [UPDATES] [--frozen]

The instruction-path matching head (:mod:`dgnav.model.path_matching`) reads a route through the
graph transformer's word attention, and alone it never left chance (``match_only.py``). This
probe trains a fresh DGNav planner with instruction-route alignment
(:mod:`dgnav.model.route_alignment`: the pooled words against the mean of the route's visited
input tokens, no cross-attention) on that loss alone: each update takes 32 random Stage A train
rollouts of the quick profile, each with one of its path's instructions or 20 paraphrases (drawn
again every pass; :func:`~dgnav.train.alignment_pretraining.pretrain_alignment`, the stage that
``PlannerTrainConfig.align_pretrain_updates`` runs before Stage A). With ``--frozen`` only the
alignment head trains (the planner's encoders stay at their initialisation): how far the inputs
align without training the encoders.

Every 250 updates it prints, on the val_seen rollouts in groups of 8, how often a route's own
instruction scores highest (:func:`~dgnav.train.step_metrics.evaluate_alignment`; chance 12.5 %)
and how often it beats its own left-right swap (:func:`~dgnav.data.augment.mirror_instruction`;
chance 50 %; only instructions that name a side). UPDATES defaults to 1000. Run from the folder
holding runs/.
"""
import sys

import numpy as np
import torch

from dgnav.model.policy import DGNavPlanner, PlannerConfig
from dgnav.model.route_alignment import ALIGN_ROUTES
from dgnav.train.alignment_pretraining import pretrain_alignment
from dgnav.train.pipeline import RunPaths
from dgnav.train.stage_a import stage_a_samples
from dgnav.train.step_metrics import evaluate_alignment


@torch.no_grad()
def beats_swap(model, val) -> float:
    """Share of val routes (naming a side) that score their own words above the left-right swap."""
    model.eval()
    routes = [i for i in val.route_rollouts() if val.sided[i][val.drawn[i]]]
    wins = 0
    for a in range(0, len(routes), ALIGN_ROUTES):
        group = routes[a:a + ALIGN_ROUTES]
        own = model.alignment_logits(val.align_batch(group)[0]).diagonal()
        saved = list(val.words)
        for i in group:
            val.words[i] = val.mirror_options[i][val.drawn[i]]
        swapped = model.alignment_logits(val.align_batch(group)[0]).diagonal()
        val.words[:] = saved
        wins += int((own > swapped).sum())
    model.train()
    return wins / max(len(routes), 1)


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    updates = int(args[0]) if args else 1000
    frozen = "--frozen" in sys.argv
    train, val = stage_a_samples(RunPaths("quick"), "R2R_CE", progress=False, paraphrases=20, mirror=True)
    torch.manual_seed(0)
    model = DGNavPlanner(PlannerConfig.preset("dgnav", route_alignment=True))
    if frozen:
        for p in model.parameters():
            p.requires_grad_(False)
        for p in model.aligner.parameters():
            p.requires_grad_(True)

    def report(u, loss=None):
        trained = "" if loss is None else f" (train loss {loss:.3f}, chance {np.log(ALIGN_ROUTES):.2f})"
        print(f"update {u}{trained}: val_seen: own wins {100 * evaluate_alignment(model, val)['align_accuracy']:.1f} "
              f"% of 8, beats its swap {100 * beats_swap(model, val):.1f} %", flush=True)

    print(f"{len(train.route_rollouts())} train routes, {updates} updates of {ALIGN_ROUTES}"
          f"{' (encoders frozen)' if frozen else ''}", flush=True)
    report(0)
    pretrain_alignment(model, train, updates, lr=3e-4, progress=False, every=250, report=report)


if __name__ == "__main__":
    main()
