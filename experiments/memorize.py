"""Can the planner memorise a few Stage A train rollouts? A check on labels and capacity.

    python experiments/memorize.py [ROLLOUTS] [UPDATES] [LR]

Trains a fresh DGNav planner (the plain preset) on the first ROLLOUTS (default 64) Stage A train
rollouts of the quick profile, each always with its path's first instruction, for UPDATES
(default 400) updates of 4 rollouts, then prints its teacher agreement on those very steps (eval
mode) with the true words and with the words shuffled across the rollouts. A planner that cannot
reach near 100 % on a couple of thousand steps it has seen twenty times has inputs that do not
determine its labels (a bug, or states the teacher labels inconsistently), or cannot fit them.
Run from the folder holding runs/.
"""
import sys

import numpy as np
import torch
import torch.nn.functional as F

from dgnav.eval.agreement import with_shuffled_words
from dgnav.model.policy import DGNavPlanner, PlannerConfig
from dgnav.run_paths import RunPaths
from dgnav.train.stage_a_data import stage_a_samples


@torch.no_grad()
def agreement(model, samples, steps) -> float:
    model.eval()
    correct = 0
    for i in range(0, len(steps), 128):
        inputs, labels = samples.batch(steps[i:i + 128])
        correct += int((model(inputs)["logits"].argmax(-1) == labels).sum())
    model.train()
    return 100 * correct / len(steps)


def main():
    n_rollouts = int(sys.argv[1]) if len(sys.argv) > 1 else 64
    updates = int(sys.argv[2]) if len(sys.argv) > 2 else 400
    lr = float(sys.argv[3]) if len(sys.argv) > 3 else 3e-4
    train, _ = stage_a_samples(RunPaths("quick"), "R2R_CE", progress=False)
    steps = train.rollout_steps(range(n_rollouts))
    torch.manual_seed(0)
    model = DGNavPlanner(PlannerConfig.preset("medium"))
    opt = torch.optim.AdamW(model.param_groups(lr, 10 * lr), weight_decay=0.01)
    rng = np.random.default_rng(0)
    shuffled = with_shuffled_words(train, 0)
    print(f"{n_rollouts} rollouts, {len(steps)} steps; lr {lr}")
    for u in range(1, updates + 1):
        inputs, labels = train.rollout_batch(rng.choice(n_rollouts, 4, replace=False))
        loss = F.cross_entropy(model(inputs)["logits"], labels)
        opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
        opt.step()
        if u % 100 == 0 or u == updates:
            print(f"update {u}: loss {loss.item():.3f}, agreement on these steps "
                  f"{agreement(model, train, steps):.1f} % (shuffled words {agreement(model, shuffled, steps):.1f} %)",
                  flush=True)


if __name__ == "__main__":
    main()
