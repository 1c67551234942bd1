"""Does OSR change when every near-goal point is scored with NE's geodesic instead of the fast-marching
estimate (docs/findings.md, "Reviews of the simulator, the agent and the figures")?

    python experiments/osr_geodesic.py EVAL_FOLDER [EVAL_FOLDER ...]

Each folder is an evaluation (e.g. ``runs/quick/eval/dgnav_reading/R2R_CE_test_fixed0.5_learned``)
whose records were scored before OSR used the exact geodesic (commit 3a23a4b). For the trajectory
points within 3 m of the goal in a straight line (the only ones OSR asks about), it prints how far the
fast-marching estimate (``NavMesh.distance_to_goal``) lies from the taut shortest path
(``NavMesh.geodesic_distance``), and the episodes whose recorded OSR the exact geodesic flips.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from dgnav.data.store import Benchmark
from dgnav.eval.metrics import SUCCESS_DISTANCE_M
from dgnav.eval.records import read_records


def main(folders: list[str]) -> None:
    for folder in map(Path, folders):
        config = json.loads((folder / "eval_config.json").read_text())["config"]
        bench = Benchmark(folder.parents[2] / "benchmark")  # runs/<profile>/eval/<name>/<tag>
        episodes = {str(e.episode_id): e for e in bench.episodes(config["dataset"], config["split"])}
        meshes, gaps, flips, records = {}, [], [], read_records(folder / "records.jsonl")
        for rec in records:
            ep = episodes[rec["episode_id"]]
            nav = meshes.setdefault(ep.scene_id, bench.navmesh(ep.scene_id))
            traj, goal = np.asarray(rec["trajectory"], float), np.asarray(ep.goal_xy, float)
            near = traj[np.linalg.norm(traj - goal, axis=1) <= SUCCESS_DISTANCE_M]
            exact = [nav.geodesic_distance(p, goal) for p in near]
            gaps += [nav.distance_to_goal(p, goal) - d for p, d in zip(near, exact)]
            osr = float(min(exact + [rec["metrics"]["NE"]]) <= SUCCESS_DISTANCE_M)
            if osr != rec["metrics"]["OSR"]:
                flips.append(f"{rec['episode_id']} ({rec['metrics']['OSR']:.0f} -> {osr:.0f})")
        g = np.asarray(gaps)
        around = g[np.abs(g) > 1e-9]  # points without a clear line of sight (else both are Euclidean)
        print(f"{folder.parent.name}/{folder.name}: {len(records)} episodes, {len(g)} near points, "
              f"{len(around)} without a line of sight: estimate - exact mean {around.mean():+.3f} m, "
              f"range [{around.min():+.3f}, {around.max():+.3f}] m; OSR flips: {', '.join(flips) or 'none'}"
              if len(around) else f"{folder.name}: no near point without a line of sight")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
