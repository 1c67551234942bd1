"""A goal-head planner's error in placing the goal, on val_seen, by the goal's distance and by step.

    python experiments/goal_error.py NAME [train]

For a planner trained with ``PlannerConfig.goal_head``: the mean Euclidean error (m) of its
predicted goal against the true one, with the true and with shuffled words, next to the error of
the best constant guess (the mean offset), grouped by how far the goal is and by the step. On
val_seen, or with ``train`` on its own Stage A train rollouts (each with its path's first
instruction). Run from the folder holding runs/.
"""
import sys

import numpy as np
import torch

from dgnav.eval.agreement import with_shuffled_words
from dgnav.train.pipeline import RunPaths
from dgnav.train.planner import load_planner
from dgnav.train.stage_a import stage_a_samples

BINS_M = ((0, 2), (2, 4), (4, 7), (7, 10), (10, 30))


def predictions(planner, samples, batch_size: int = 128):
    goals, targets, steps = [], [], []
    with torch.inference_mode():
        for i in range(0, len(samples), batch_size):
            idx = range(i, min(i + batch_size, len(samples)))
            goals.append(planner(samples.batch(idx)[0])["goal_xy"])
            targets.append(samples.goal_offsets(idx))
            steps += [samples.index[k][1] for k in idx]
    return torch.cat(goals).numpy(), torch.cat(targets).numpy(), np.array(steps)


def main():
    paths = RunPaths("quick")
    planner = load_planner(paths.planner(sys.argv[1]))
    if planner.goal is None:
        raise SystemExit(f"{sys.argv[1]} has no goal head (PlannerConfig.goal_head)")
    train, val = stage_a_samples(paths, "R2R_CE", progress=False, text_layer=planner.config.text_layer,
                                 goal_offsets=True, start_poses=planner.config.start_frame)
    chosen = train if sys.argv[2:] == ["train"] else val
    for words, samples in (("true", chosen), ("shuffled", with_shuffled_words(chosen, 0))):
        goal, target, steps = predictions(planner, samples)
        dist, error = np.linalg.norm(target, axis=1), np.linalg.norm(goal - target, axis=1)
        constant = np.linalg.norm(target - target.mean(0), axis=1)
        print(f"{words} words: error {error.mean():.2f} m (best constant {constant.mean():.2f} m)")
        groups = [(f"goal {lo}-{hi} m", (dist >= lo) & (dist < hi)) for lo, hi in BINS_M]
        groups += [(f"step {k + 1}", steps == k) for k in range(3)] + [("steps 4+", steps >= 3)]
        for name, m in groups:
            print(f"  {name:<12} n {m.sum():5d}: error {error[m].mean():5.2f} m, goal {dist[m].mean():5.2f} m away")


if __name__ == "__main__":
    main()
