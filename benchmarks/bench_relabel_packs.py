"""Relabelled-goal training batches: random packs vs packs by source rollout.

Run: .venv/bin/python benchmarks/bench_relabel_packs.py [--profile quick] [--batches 20]
     [--config experiments/configs/dgnav_relabel.yaml]

Builds the config's Stage A train samples (relabels included; the rollouts and relabels must
exist, e.g. from ``dgnav train --config experiments/configs/dgnav_relabel.yaml``) once with each
``relabel_packs`` and times training batches (forward, backward) of ``rollouts_per_batch``
relabel packs, the two packings in interleaved rounds so machine noise hits them alike. Prints
steps and panoramas per batch, seconds per batch and per 1000 relabelled steps, and the
estimated epoch time of each (the rollout batches timed too).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import torch
import torch.nn.functional as F

from dgnav.config import load_run_config
from dgnav.model.policy import DGNavPlanner
from dgnav.train.pipeline import RunPaths
from dgnav.train.stage_a import stage_a_samples


def batches(samples, first_pack: int, per_batch: int, count: int, seed: int = 0):
    """``count`` batches of shuffled pack units and of rollout units, as index lists (units drawn
    again once used up: a small profile has few)."""
    rng = np.random.default_rng(seed)
    packs = np.concatenate([rng.permutation(np.arange(first_pack, len(samples.units))) for _ in range(count)])
    rollouts = np.concatenate([rng.permutation(np.arange(first_pack)) for _ in range(count)])
    return ([samples.unit_steps(packs[k * per_batch:(k + 1) * per_batch]) for k in range(count)],
            [samples.unit_steps(rollouts[k * per_batch:(k + 1) * per_batch]) for k in range(count)])


def step_time(model, samples, idx) -> tuple[float, int]:
    t0 = time.perf_counter()
    inputs, labels = samples.batch(idx)
    F.cross_entropy(model(inputs)["logits"], labels).backward()
    model.zero_grad(set_to_none=True)
    return time.perf_counter() - t0, len(inputs.views)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--profile", default="quick")
    parser.add_argument("--config", default="experiments/configs/dgnav_relabel.yaml")
    parser.add_argument("--batches", type=int, default=20)
    args = parser.parse_args()
    run = load_run_config(args.config)
    cfg = run.train
    paths = RunPaths(args.profile)
    samples = {}
    for packs in ("random", "rollout"):
        samples[packs], _ = stage_a_samples(paths, run.dataset, 2, run.seed, False, cfg.planner.text_layer,
                                            cfg.paraphrases, cfg.mirror_p > 0, cfg.planner.sub_instruction_pointer,
                                            max(cfg.relabel_share, 0.01), cfg.relabel_goals_per_step, packs)
    first = next(i for i, r in enumerate(samples["random"].rollouts) if "views_of" in r)
    torch.manual_seed(0)
    model = DGNavPlanner(cfg.planner).train()
    print(f"[{args.profile}] threads {torch.get_num_threads()}; {first} rollouts, "
          + ", ".join(f"{k}: {len(s.units) - first} relabel packs" for k, s in samples.items()))
    plan = {k: batches(s, first, cfg.rollouts_per_batch, args.batches) for k, s in samples.items()}
    times = {k: {"packs": [], "rollouts": [], "views": [], "steps": []} for k in samples}
    for k in samples:  # warm-up
        step_time(model, samples[k], plan[k][0][0])
    for b in range(args.batches):
        for k, s in samples.items():
            t, views = step_time(model, s, plan[k][0][b])
            times[k]["packs"].append(t)
            times[k]["views"].append(views)
            times[k]["steps"].append(len(plan[k][0][b]))
            times[k]["rollouts"].append(step_time(model, s, plan[k][1][b])[0])
    print(f"{'packs':<9}{'steps/batch':>12}{'panoramas':>11}{'s/batch':>9}{'s/1k steps':>12}{'epoch est.':>12}")
    for k, s in samples.items():
        t = times[k]
        per_step = sum(t["packs"]) / sum(t["steps"])
        relabelled = sum(len(u) for u in s.units[first:])
        epoch_s = relabelled * per_step + first / cfg.rollouts_per_batch * statistics.median(t["rollouts"])
        print(f"{k:<9}{np.mean(t['steps']):>12.1f}{np.mean(t['views']):>11.1f}{statistics.median(t['packs']):>9.3f}"
              f"{1e3 * per_step:>12.2f}{epoch_s / 60:>10.1f} m")
    ratio = (sum(times["random"]["packs"]) / sum(times["random"]["steps"])) / \
        (sum(times["rollout"]["packs"]) / sum(times["rollout"]["steps"]))
    print(f"time per relabelled step, random / by-rollout packs: x{ratio:.2f}")


if __name__ == "__main__":
    main()
