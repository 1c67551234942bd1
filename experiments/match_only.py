"""Can the planner learn instruction-path matching at all, with nothing else to learn?

    python experiments/match_only.py [UPDATES] [--no-swap]

Trains a fresh DGNav planner with the matching head (:mod:`dgnav.model.path_matching`) on the
matching loss alone: each update takes 8 random Stage A train rollouts of the quick profile, each
with one of its path's instructions or 20 paraphrases (drawn again every pass over the rollouts),
and scores each route's last step against its own instruction, its left-right swap and two other
rollouts' (with ``--no-swap``: the other rollouts' only, the easier task). Every 250 updates it
prints how often the own instruction wins on the val_seen rollouts, beats its swap and beats the
other rollouts' (:func:`~dgnav.train.step_metrics.evaluate_matching`). UPDATES defaults to 3000 (about 8 passes
over the 1440 train rollouts; Stage A's 3 epochs give the head about 1100 updates). Run from the
folder holding runs/.
"""
import sys

import numpy as np
import torch

from dgnav.model.path_matching import MATCH_ROUTES, match_loss
from dgnav.model.policy import DGNavPlanner, PlannerConfig
from dgnav.train.pipeline import RunPaths
from dgnav.train.stage_a import stage_a_samples
from dgnav.train.step_metrics import evaluate_matching


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    updates = int(args[0]) if args else 3000
    swap = "--no-swap" not in sys.argv
    train, val = stage_a_samples(RunPaths("quick"), "R2R_CE", progress=False, paraphrases=20, mirror=True)
    torch.manual_seed(0)
    model = DGNavPlanner(PlannerConfig.preset("dgnav", path_matching=True))
    opt = torch.optim.AdamW(model.param_groups(3e-4, 3e-3), weight_decay=0.01)
    rng = np.random.default_rng(0)
    n = len(train.rollouts)
    passes, order = 0, np.zeros(0, int)
    print(f"{n} train rollouts, {updates} updates of {MATCH_ROUTES} routes; candidates: own, "
          f"{'swap, ' if swap else ''}2 others", flush=True)
    losses = []
    for u in range(1, updates + 1):
        if len(order) < MATCH_ROUTES:  # a new pass: new instructions drawn, a new order
            train.draw_instructions(0, passes)
            order, passes = rng.permutation(n), passes + 1
        routes, order = order[:MATCH_ROUTES], order[MATCH_ROUTES:]
        inputs, valid = train.match_batch(train.rollout_steps(routes))
        if not swap:
            valid[:, 1] = False
        loss = match_loss(model(inputs)["match_logits"].view(valid.shape), valid)  # (R, C)
        opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
        opt.step()
        losses.append(loss.item())
        if u % 250 == 0 or u == updates:
            m = evaluate_matching(model, val)
            print(f"update {u} (pass {passes}): train loss {np.mean(losses[-250:]):.3f}; val_seen: own wins "
                  f"{100 * m['match_accuracy']:.1f} %, beats its swap {100 * m['match_side_accuracy']:.1f} %, beats "
                  f"the others {100 * m['match_other_accuracy']:.1f} %", flush=True)


if __name__ == "__main__":
    main()
