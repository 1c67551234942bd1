"""Planner benchmark: forward latency vs number of graph tokens, DGNav vs the ETPNav baseline.

Run: .venv/bin/python benchmarks/bench_planner.py [--sizes 10 25 50 100 200] [--batch 1] [--rounds 20]
     [--size dgnav|paper]

For N graph tokens (1 STOP, a third visited, the rest ghosts; 40 instruction words), prints the
median forward time (eval mode, no grad) of the default DGNav planner and of the baseline
(E_sem and E_inst off), on CPU and, when one is present, on the GPU; then DGNav's overhead
ratio at N = 25 and the parameter counts of the presets. Both models are timed in interleaved
rounds so machine noise hits them alike.
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace

import torch

from dgnav.model.planner_inputs import NODE_GHOST, NODE_STOP, NODE_VISITED, PlannerInputs
from dgnav.model.policy import DGNavPlanner, PlannerConfig


def make_inputs(n: int, batch: int, config: PlannerConfig, device) -> PlannerInputs:
    p = max(n // 3, 1)
    g = n - 1 - p
    node_type = torch.tensor([NODE_STOP] + [NODE_VISITED] * p + [NODE_GHOST] * g).repeat(batch, 1)
    tensors = (torch.randn(batch, 40, config.text_dim), torch.ones(batch, 40, dtype=torch.bool), torch.arange(batch),
               torch.randn(batch * p, 12, config.view_dim), torch.arange(batch * p).reshape(batch, p),
               torch.randint(0, batch * p * 12, (batch, g, 2)), torch.ones(batch, g, 2, dtype=torch.bool), node_type,
               torch.randn(batch, n, 7), torch.rand(batch, n, n) * 20)
    return PlannerInputs(*(t.to(device) for t in tensors))


@torch.no_grad()
def time_pair(models: dict, x: PlannerInputs, rounds: int, device) -> dict[str, float]:
    times = {k: [] for k in models}
    for m in models.values():
        m(x)  # warm-up
    for _ in range(rounds):
        for name, m in models.items():
            if device.type == "cuda":
                torch.cuda.synchronize()
            t0 = time.perf_counter()
            m(x)
            if device.type == "cuda":
                torch.cuda.synchronize()
            times[name].append(time.perf_counter() - t0)
    return {k: statistics.median(v) for k, v in times.items()}


def run(device, sizes, batch: int, rounds: int, size: str = "dgnav"):
    torch.manual_seed(0)
    base = PlannerConfig.preset(size)
    models = {"dgnav": DGNavPlanner(base).to(device).eval(),
              "baseline": DGNavPlanner(replace(base, use_esem=False, use_einst=False)).to(device).eval()}
    print(f"[{device}] {size} size (hidden {base.hidden}), batch {batch}, threads {torch.get_num_threads()}")
    print(f"{'N':>5} {'dgnav ms':>10} {'baseline ms':>12} {'ratio':>7}")
    at25 = None
    for n in sizes:
        t = time_pair(models, make_inputs(n, batch, models["dgnav"].config, device), rounds, device)
        ratio = t["dgnav"] / t["baseline"]
        print(f"{n:>5} {1e3 * t['dgnav']:>10.2f} {1e3 * t['baseline']:>12.2f} {ratio:>7.3f}")
        if n == 25:
            at25 = ratio
    if at25 is not None:
        print(f"DGNav overhead over the ETPNav baseline at N = 25: x{at25:.3f} ({100 * (at25 - 1):+.1f} %)")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 25, 50, 100, 200])
    parser.add_argument("--batch", type=int, default=1)
    parser.add_argument("--rounds", type=int, default=20)
    parser.add_argument("--size", choices=("dgnav", "paper"), default="dgnav", help="model size preset")
    args = parser.parse_args()
    for name in ("dgnav", "baseline", "paper"):
        print(f"parameters [{name}]: {DGNavPlanner(PlannerConfig.preset(name)).num_parameters() / 1e6:.2f} M")
    run(torch.device("cpu"), args.sizes, args.batch, args.rounds, args.size)
    if torch.cuda.is_available():
        run(torch.device("cuda"), args.sizes, args.batch, args.rounds, args.size)


if __name__ == "__main__":
    main()
