"""Can the planner's own encoders align an instruction with its route, dual-encoder style?

    python experiments/align_only.py [UPDATES] [--frozen]

The instruction-path matching head (:mod:`dgnav.model.path_matching`) reads a route through the
graph transformer's word attention, and alone it never left chance (``match_only.py``). This
probe trains a fresh DGNav planner with instruction-route alignment
(:mod:`dgnav.model.route_alignment`: the pooled words against the mean of the route's visited
input tokens, no cross-attention) on that loss alone: each update takes 32 random Stage A train
rollouts of the quick profile, each with one of its path's instructions or 20 paraphrases (drawn
again every pass). With ``--frozen`` only the alignment head trains (the planner's encoders stay
at their initialisation): how far the inputs align without training the encoders.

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
from dgnav.model.route_alignment import ALIGN_ROUTES, alignment_loss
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
    params = list((model.aligner if frozen else model).parameters())
    opt = torch.optim.AdamW(params, lr=3e-4, weight_decay=0.01)
    rng = np.random.default_rng(0)
    routes = train.route_rollouts()

    def report(u, note=""):
        print(f"update {u}{note}: val_seen: own wins {100 * evaluate_alignment(model, val)['align_accuracy']:.1f} % "
              f"of 8, beats its swap {100 * beats_swap(model, val):.1f} %", flush=True)

    print(f"{len(routes)} train routes, {updates} updates of {ALIGN_ROUTES}"
          f"{' (encoders frozen)' if frozen else ''}", flush=True)
    report(0)
    passes, order, losses = 0, np.zeros(0, int), []
    for u in range(1, updates + 1):
        if len(order) < ALIGN_ROUTES:  # a new pass: new instructions drawn, a new order
            train.draw_instructions(0, passes)
            order, passes = rng.permutation(len(routes)), passes + 1
        pick, order = order[:ALIGN_ROUTES], order[ALIGN_ROUTES:]
        inputs, same = train.align_batch([routes[k] for k in pick])
        loss = alignment_loss(model.alignment_logits(inputs), same)
        opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(params, 1.0)
        opt.step()
        losses.append(loss.item())
        if u % 250 == 0 or u == updates:
            report(u, f" (pass {passes}; train loss {np.mean(losses[-250:]):.3f}, chance {np.log(ALIGN_ROUTES):.2f})")


if __name__ == "__main__":
    main()
