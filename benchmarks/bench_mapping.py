"""Mapping benchmark: TopoGraph update cost as the map grows, planner distance matrix, waypoint
predictor inference per panorama.

Run: .venv/bin/python benchmarks/bench_mapping.py [--checkpoint runs/quick/waypoints/predictor.pt]

A graph of N nodes (half visited on a connected chain, half ghosts) is spread over a 30 m
square; one update inserts 5 candidates (the waypoint predictor's maximum) with gamma 0.5 m.
Each timing is the median of several rounds on fresh copies of the same graph. The growth
ratio t(400) / t(25) is printed: linear cost would give 16, quadratic 256.
"""

from __future__ import annotations

import argparse
import copy
import statistics
import time

import numpy as np

from dgnav.mapping.topo_graph import TopoGraph


def make_graph(n_nodes: int, rng) -> TopoGraph:
    g = TopoGraph()
    n_visited = max(n_nodes // 2, 1)
    prev = None
    for p in rng.uniform(0, 30, (n_visited, 2)):
        prev = g.add_visited(p, link_to=prev)
    g.update(prev, rng.uniform(0, 30, (n_nodes - n_visited, 2)), gamma_m=1e-6)
    assert g.num_nodes == n_nodes
    return g


def time_it(fn, rounds: int) -> float:
    times = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def bench_graph(sizes, rounds: int, seed: int):
    rng = np.random.default_rng(seed)
    rows = []
    for n in sizes:
        g = make_graph(n, rng)
        cands = rng.uniform(0, 30, (5, 2))
        copies = iter([copy.deepcopy(g) for _ in range(rounds)])
        current = g.num_visited - 1

        def one_update(copies=copies, current=current, cands=cands):
            next(copies).update(current, cands, 0.5)

        t_update = time_it(one_update, rounds)
        t_matrix = time_it(g.distance_matrix, rounds)
        rows.append((n, t_update, t_matrix))
        print(f"N = {n:4d}: update (5 candidates) {1e3 * t_update:7.3f} ms, "
              f"distance matrix {1e3 * t_matrix:7.2f} ms")
    (n0, u0, m0), (n1, u1, m1) = rows[0], rows[-1]
    print(f"growth {n0} -> {n1} nodes (x{n1 / n0:.0f}): update x{u1 / u0:.1f}, distance matrix x{m1 / m0:.1f}")


def bench_predictor(checkpoint: str | None, rounds: int, resolution_px: int):
    import torch

    from dgnav.mapping.waypoints import WaypointPredictor, load_predictor

    torch.set_num_threads(max(torch.get_num_threads(), 1))
    model = load_predictor(checkpoint) if checkpoint else WaypointPredictor().eval()
    obs = {"depth": np.random.default_rng(0).uniform(0.2, 8, (12, resolution_px, resolution_px)).astype(np.float32)}
    model.candidates(observation=obs)  # warm-up
    t = time_it(lambda: model.candidates(observation=obs), rounds)
    n_params = sum(p.numel() for p in model.parameters())
    print(f"waypoint predictor ({n_params / 1e3:.0f} k parameters, {'trained' if checkpoint else 'untrained'}): "
          f"{1e3 * t:.2f} ms per {resolution_px} px panorama (heatmap + NMS, batch 1, "
          f"{torch.get_num_threads()} threads)")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[25, 100, 400])
    parser.add_argument("--rounds", type=int, default=30)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--checkpoint", default=None)
    parser.add_argument("--resolution", type=int, default=64)
    args = parser.parse_args()
    bench_graph(args.sizes, args.rounds, args.seed)
    bench_predictor(args.checkpoint, args.rounds, args.resolution)


if __name__ == "__main__":
    main()
