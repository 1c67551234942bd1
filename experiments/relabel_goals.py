"""New (instruction, label) pairs for Stage A's recorded states, with no rendering.

    python experiments/relabel_goals.py OUT [--per-step N] [--workers W]

Every recorded train step k of a teacher rollout is a map the planner has seen, reached by the
route the rollout walked. A new goal g' (a navigation-graph node 0.5-12 m from the agent, at
random) gives a new path: the route walked so far, then the shortest path from the agent to g'.
The generator writes an R2R-style instruction for that path (``dgnav.data.instructions``, with
its sub-instructions), and the geodesic teacher labels step k for g' (STOP within 1.5 m, else
the ghost geodesically nearest g'). So one rendered state gets instructions whose correct
action differs: the words, not the place, decide the label.

The records hold only each ghost's bearing and distance from the agent, not the agent's
heading; the heading is recovered from the visited nodes (node 0 is the start, and every
visited node is an earlier position of the rollout), and checked: the teacher's label for the
rollout's own goal, recomputed from the recovered ghost positions, is printed next to the
recorded one. Writes OUT (torch file): one dict per new sample (source rollout index in Stage
A's train list, step, text, sub-instruction char spans and at_m, progress_m, label).
"""
import argparse
import math
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import torch
from tqdm.auto import tqdm

from dgnav.agent.graph_inputs import DIST_SCALE_M  # pos_features[:, 4] is the Euclidean distance / 30 m
from dgnav.agent.teacher import GeodesicTeacher
from dgnav.data.augment import STYLE
from dgnav.data.instructions import generate_instruction
from dgnav.data.path_facts import analyse_path
from dgnav.data.store import Benchmark
from dgnav.data.sub_instructions import along_path_m
from dgnav.errors import SceneError
from dgnav.train.offline import load_rollouts
from dgnav.train.pipeline import RunPaths

GOAL_RANGE_M = (0.5, 12.0)


def recover_heading(record, earlier_xy: np.ndarray, start_heading_rad: float) -> float:
    """The agent's heading at ``record``: the one that puts the visited nodes (bearing, distance
    in the position features) closest to positions the rollout has occupied (a 0.25 deg grid)."""
    if len(earlier_xy) == 1:
        return start_heading_rad
    f = record.pos_features[1:1 + record.num_visited]
    bearing, dist = np.arctan2(f[:, 0], f[:, 1]), f[:, 4] * DIST_SCALE_M
    far = dist > 0.3
    if not far.any():
        return start_heading_rad
    h = np.linspace(-math.pi, math.pi, 1440, endpoint=False)[:, None]  # (H, 1)
    here = earlier_xy[-1]
    q = here + np.stack([dist[far] * np.cos(h + bearing[far]), dist[far] * np.sin(h + bearing[far])], -1)  # (H, V, 2)
    err = np.linalg.norm(q[:, :, None] - earlier_xy[None, None], axis=-1).min(-1).sum(-1)  # (H,)
    return float(h[int(np.argmin(err)), 0])


def ghost_positions(record, here, heading_rad: float) -> np.ndarray:
    f = record.pos_features[1 + record.num_visited:]
    bearing, dist = np.arctan2(f[:, 0], f[:, 1]), f[:, 4] * DIST_SCALE_M
    return np.asarray(here) + np.stack([dist * np.cos(heading_rad + bearing), dist * np.sin(heading_rad + bearing)], -1)


def teacher_label(teacher: GeodesicTeacher, record, here, ghosts_xy: np.ndarray) -> int:
    """Token index of the teacher's choice (0 = STOP) among ghosts at ``ghosts_xy``, as
    :meth:`GeodesicTeacher.choose` makes it on a TopoGraph."""
    if teacher.distance_m(here) < teacher.stop_radius_m or not len(ghosts_xy):
        return 0
    d = [teacher.distance_m(g) for g in ghosts_xy]
    if not np.isfinite(d).any():
        return 0
    return 1 + record.num_visited + min(range(len(d)), key=lambda j: (d[j], record.ghost_ids[j]))


def walked_route(navmesh, positions: np.ndarray) -> np.ndarray:
    """The route through the rollout's positions, each leg a shortest path (the controller walks the map)."""
    legs = [positions[:1]]
    for a, b in zip(positions[:-1], positions[1:]):
        if np.linalg.norm(b - a) < 1e-6:
            continue
        try:
            legs.append(navmesh.shortest_path(a, b)[1:])
        except SceneError:
            legs.append(b[None])
    return np.concatenate(legs)


def _relabel(args):
    bench_root, rollouts, first, per_step, seed = args
    bench = Benchmark(bench_root)
    episodes = {str(e.episode_id): e for e in bench.episodes("R2R_CE", "train")}
    out, checks = [], [0, 0]
    for n, r in enumerate(rollouts):
        i = first + n
        e = episodes[r["episode_id"]]
        spec, navmesh = bench.scene(e.scene_id), bench.navmesh(e.scene_id)
        nodes = bench.navgraph(e.scene_id).nodes
        positions = np.array([rec.position_xy for rec in r["records"]], float)
        rng = np.random.default_rng([seed, i])
        for k, rec in enumerate(r["records"]):
            if rec.label < 0:
                continue
            here = positions[k]
            heading = recover_heading(rec, positions[:k + 1], e.start_heading_rad)
            ghosts = ghost_positions(rec, here, heading)
            checks[0] += teacher_label(GeodesicTeacher(navmesh, e.goal_xy), rec, here, ghosts) == rec.label
            checks[1] += 1
            field = navmesh.distance_field(navmesh.snap(here) if not navmesh.is_navigable(here) else here)
            cells = [navmesh.grid.cell_of(p) for p in nodes]
            d_nodes = np.array([field[c] for c in cells])
            near = np.flatnonzero((d_nodes >= GOAL_RANGE_M[0]) & (d_nodes <= GOAL_RANGE_M[1]))
            if not len(near):
                continue
            prefix = walked_route(navmesh, positions[:k + 1])
            for goal in nodes[rng.choice(near, size=min(per_step, len(near)), replace=False)]:
                try:
                    path = np.concatenate([prefix, navmesh.shortest_path(here, goal)[1:]])
                except SceneError:
                    continue
                gen = generate_instruction(analyse_path(spec, path, e.start_heading_rad), rng, STYLE["R2R_CE"])
                label = teacher_label(GeodesicTeacher(navmesh, goal), rec, here, ghosts)
                out.append({"rollout": i, "step": k, "text": gen.text, "label": label,
                            "subs": [(s.start, s.end, s.at_m) for s in gen.sub_instructions],
                            "progress_m": along_path_m(path, here)})
    return out, checks


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--per-step", type=int, default=1)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    paths = RunPaths("quick")
    shards = sorted(paths.rollouts("R2R_CE", "train", 0).glob("shard_*.pt"))
    rollouts = load_rollouts(shards)
    for r in rollouts:
        del r["views"]
    chunk = 40
    jobs = [(str(paths.benchmark), rollouts[i:i + chunk], i, args.per_step, args.seed)
            for i in range(0, len(rollouts), chunk)]
    samples, ok, total = [], 0, 0
    with ProcessPoolExecutor(args.workers) as pool:
        for out, (a, b) in tqdm(pool.map(_relabel, jobs), total=len(jobs), desc="relabel"):
            samples += out
            ok, total = ok + a, total + b
    print(f"recovered-map teacher labels for the rollouts' own goals: {ok}/{total} = {100 * ok / total:.1f} % "
          f"agree with the recorded ones")
    labels = np.array([s["label"] for s in samples])
    print(f"{len(samples)} new samples from {len(rollouts)} rollouts; STOP labels {100 * np.mean(labels == 0):.1f} %")
    tmp = Path(args.out + ".tmp")
    torch.save(samples, tmp)
    tmp.replace(args.out)


if __name__ == "__main__":
    sys.exit(main())
