"""Stage A training-step benchmark: where a planner update's time goes.

Run: .venv/bin/python benchmarks/bench_train_step.py [--config configs/dgnav.yaml] [--profile quick]
     [--batches 20] [--threads 2] [--ops] [--nondeterministic]

Builds the config's Stage A train samples exactly as ``dgnav train`` does (from the run folder's
recorded rollouts; a run folder without them records them first, which takes long), then times
``--batches`` updates of ``rollouts_per_batch`` shuffled training units, split into: collating the
batch (``StepSamples.batch``), the forward pass with the loss (``StageALoss`` less its collate),
the backward pass, and clipping with the AdamW step. Prints the median of each in ms, the steps a
batch, and the epoch time those medians imply. ``--ops`` adds torch.profiler's top operators by
self CPU time over five more updates. The updates run with deterministic kernels, as training does
(``dgnav.train.loop.deterministic_algorithms``); ``--nondeterministic`` times PyTorch's defaults.
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import time

import numpy as np
import torch

from dgnav.config import load_run_config
from dgnav.model.policy import DGNavPlanner
from dgnav.run_paths import RunPaths
from dgnav.stages.training import stage_a_options
from dgnav.train.loop import deterministic_algorithms
from dgnav.train.stage_a_data import stage_a_samples
from dgnav.train.stage_a_loss import StageALoss

PARTS = ("collate", "forward+loss", "backward", "clip+step")


def update(objective, opt, params, train, units, grad_clip) -> dict[str, float]:
    """One timed update on ``units``; returns each part's seconds and the batch's step count."""
    t0 = time.perf_counter()
    idx = train.unit_steps(units)
    train.batch(idx)
    t1 = time.perf_counter()
    loss = objective(units)  # collates again: its collate time is subtracted below
    t2 = time.perf_counter()
    opt.zero_grad()
    loss.backward()
    t3 = time.perf_counter()
    if grad_clip:
        torch.nn.utils.clip_grad_norm_(params, grad_clip)
    opt.step()
    t4 = time.perf_counter()
    return {"collate": t1 - t0, "forward+loss": max(t2 - t1 - (t1 - t0), 0.0), "backward": t3 - t2,
            "clip+step": t4 - t3, "steps": len(idx)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="configs/dgnav.yaml")
    ap.add_argument("--profile", default="quick")
    ap.add_argument("--batches", type=int, default=20)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--ops", action="store_true")
    ap.add_argument("--nondeterministic", action="store_true", help="PyTorch's default kernels")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    run = load_run_config(args.config)
    cfg = run.train
    train, _ = stage_a_samples(RunPaths(args.profile), run.dataset, 2, run.seed, True, *stage_a_options(cfg))
    torch.manual_seed(cfg.seed)
    model = DGNavPlanner(cfg.planner).train()
    objective = StageALoss(model, train, cfg)
    opt = torch.optim.AdamW(model.param_groups(cfg.lr, cfg.omega_lr), lr=cfg.lr, weight_decay=cfg.weight_decay)
    params = [p for p in model.parameters() if p.requires_grad]
    train.draw_instructions(cfg.seed, 0)
    k = cfg.rollouts_per_batch
    order = np.random.default_rng(cfg.seed).permutation(len(train.units))
    batches = [order[i * k:(i + 1) * k] for i in range(len(order) // k)]
    need = 2 + args.batches + (5 if args.ops else 0)
    if len(batches) < need:
        raise SystemExit(f"{args.config}: only {len(batches)} batches of {k} units; ask for fewer")
    kernels = contextlib.nullcontext if args.nondeterministic else deterministic_algorithms
    with kernels():
        for units in batches[:2]:  # warm-up
            update(objective, opt, params, train, units, cfg.grad_clip)
        rows = [update(objective, opt, params, train, units, cfg.grad_clip) for units in batches[2:2 + args.batches]]
    med = {p: statistics.median(r[p] for r in rows) for p in PARTS}
    total = sum(med.values())
    print(f"{run.name}: {len(train.units)} units, {k} a batch, median {statistics.median(r['steps'] for r in rows)} "
          f"steps a batch; torch threads {torch.get_num_threads()}; "
          f"{'default' if args.nondeterministic else 'deterministic'} kernels")
    for p in PARTS:
        print(f"  {p:>13}: {1000 * med[p]:8.1f} ms  ({100 * med[p] / total:4.1f} %)")
    print(f"  {'total':>13}: {1000 * total:8.1f} ms a batch -> {total * len(batches) / 60:.1f} min an epoch "
          f"({len(batches)} batches)")
    if args.ops:
        from torch.profiler import ProfilerActivity, profile

        with kernels(), profile(activities=[ProfilerActivity.CPU]) as prof:
            for units in batches[2 + args.batches:need]:
                update(objective, opt, params, train, units, cfg.grad_clip)
        print(prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=15))


if __name__ == "__main__":
    main()
