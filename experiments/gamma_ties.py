"""How often a waypoint candidate lies exactly gamma from a node, where `TopoGraph.update`'s `<=`
(attach / merge) against `<` is decided by float rounding.

The heatmap's distance bins are centred at multiples of 0.25 m and the gamma rules' bounds are 0.25
and 0.5 m, so a candidate predicted at bin 0 or 1 lies at gamma from the node it was seen from, up
to rounding. This counts, over teacher-driven map-agent episodes with the learned waypoint predictor
(paths spread over the split's houses), the candidates whose nearest visited node, or nearest ghost
as the ghosts stood before the update, lies within `TIE_M` of gamma, and how many of those `<=`
attaches: rounding decides which side of gamma such a tie falls on (`<=` and `<` differ only at exact
equality).

    PYTHONPATH=experiments .venv/bin/python experiments/gamma_ties.py --profile quick --episodes 60
"""

from __future__ import annotations

import argparse
from collections import Counter

import numpy as np

from dgnav.agent.map_agent import MapAgentConfig
from dgnav.agent.teacher_eval import run_teacher, unique_paths
from dgnav.data.store import Benchmark
from dgnav.eval.evaluate import episode_subset
from dgnav.mapping import topo_graph
from dgnav.mapping.adaptive import GammaConfig
from dgnav.mapping.waypoints import load_predictor
from dgnav.run_paths import RunPaths

TIE_M = 1e-6


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--profile", default="quick")
    ap.add_argument("--episodes", type=int, default=60)
    ap.add_argument("--gamma", type=float, default=0.5)
    args = ap.parse_args()
    paths = RunPaths(args.profile)
    bench = Benchmark(paths.benchmark)
    predictor = load_predictor(paths.predictor)
    counts, dists = Counter(), []
    original = topo_graph.TopoGraph.update

    def update(self, current, candidates, gamma_m, *a, **k):
        cands = np.asarray(candidates, float).reshape(-1, 2)
        here = self.visited_positions()[current]
        visited, ghosts = self.visited_positions(), self.ghost_positions()
        for p in cands:
            dists.append(float(np.linalg.norm(p - here)))
            d_v = float(np.min(np.linalg.norm(visited - p, axis=1)))
            d_g = float(np.min(np.linalg.norm(ghosts - p, axis=1))) if len(ghosts) else np.inf
            counts["candidates"] += 1
            for what, d in (("visited", d_v), ("ghost", d_g)):
                if abs(d - gamma_m) <= TIE_M:
                    counts[f"tie_{what}"] += 1
                    counts[f"tie_{what}_attached_by_le"] += d <= gamma_m
        return original(self, current, candidates, gamma_m, *a, **k)

    topo_graph.TopoGraph.update = update
    episodes = episode_subset(unique_paths(bench.episodes("R2R_CE", "val_unseen")), args.episodes)
    cfg = MapAgentConfig(gamma=GammaConfig(strategy="fixed", gamma_fix=args.gamma))
    records = run_teacher(bench, episodes, lambda _: predictor, cfg, "R2R_CE", "val_unseen")
    d = np.round(np.array(dists), 3)
    houses = len({e.scene_id for e in episodes})
    print(f"{len(records)} episodes in {houses} houses, fixed gamma {args.gamma} m, learned waypoints: "
          f"{counts['candidates']} candidates")
    print("candidate distance from the node it was seen from (m), most common:",
          Counter(d.tolist()).most_common(8))
    for what in ("visited", "ghost"):
        n = counts[f"tie_{what}"]
        print(f"nearest {what} within {TIE_M:g} m of gamma: {n} ({100 * n / max(counts['candidates'], 1):.2f} %), "
              f"of which `<=` attaches {counts[f'tie_{what}_attached_by_le']}")


if __name__ == "__main__":
    main()
