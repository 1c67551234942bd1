"""How often the ghost Euclidean-nearest a (noisy) goal is the teacher's choice, on Stage A's train states.

    python experiments/goal_ceiling.py

The geodesic teacher picks the ghost geodesically nearest the goal. A planner that knew where the
goal is (to within a Gaussian error of sigma metres per axis) and picked the ghost nearest that
point would agree with it this often, reported apart for the labels that go back to an earlier
frontier (``StepRecord.goes_back``) and the others. The ceiling of the goal head (removed;
docs/findings.md, "Options removed from the core"). Run from the folder holding runs/.
"""
import numpy as np

from dgnav.agent.graph_inputs import token_positions
from dgnav.data.store import Benchmark
from dgnav.run_paths import RunPaths
from dgnav.train.offline import load_rollouts

SIGMAS_M = (0, 1, 2, 3, 5)


def main():
    paths = RunPaths("quick")
    rollouts = load_rollouts(sorted(paths.rollouts("R2R_CE", "train", 0).glob("shard_*.pt")))
    episodes = Benchmark(paths.benchmark).episodes("R2R_CE", "train")
    goals = {str(e.episode_id): np.asarray(e.goal_xy, float) for e in episodes}
    rng = np.random.default_rng(0)
    hits = {}  # (kind, sigma) -> [bool]
    for r in rollouts:
        goal = goals[r["episode_id"]]
        for rec in r["records"]:
            if rec.label <= 0:  # STOP or unlabelled
                continue
            ghosts = token_positions(rec, rec.position_xy, rec.heading_rad)[rec.num_visited:]  # (G, 2)
            kind = "goes back" if rec.goes_back else "other moves"
            for sigma in SIGMAS_M:
                guess = goal + rng.normal(0, sigma, 2) if sigma else goal
                pick = int(np.argmin(np.linalg.norm(ghosts - guess, axis=1)))
                hits.setdefault((kind, sigma), []).append(pick == rec.label - 1 - rec.num_visited)
    for kind in ("goes back", "other moves"):
        row = ", ".join(f"sigma {s} m: {100 * np.mean(hits[kind, s]):.1f} %" for s in SIGMAS_M)
        print(f"{kind} ({len(hits[kind, 0])} steps): {row}")


if __name__ == "__main__":
    main()
