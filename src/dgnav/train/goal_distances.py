"""Where the goal is at each recorded Stage A step: every ghost's geodesic distance to it (for soft
targets), and its place in the agent's frame (for the goal head, :mod:`dgnav.model.goal_head`).

The geodesic ("spl") teacher (docs/design.md 2.5) labels a step with the ghost geodesically nearest
the goal; Stage A keeps only that choice. The distances it compared say more: how much worse
each other ghost is. :func:`attach_goal_distances` recomputes them from the records alone (the
ghosts' world positions from their bearings and distances and the agent's pose, as
:mod:`dgnav.train.relabel` does), with the teacher's own measure
(:meth:`~dgnav.agent.teacher.GeodesicTeacher.distance_m`), so the nearest ghost is the teacher's
choice wherever the positions are recovered exactly. ``PlannerTrainConfig.soft_target_m`` turns
them into soft targets (:func:`dgnav.train.teacher_targets.soft_teacher_targets`). R2R only: the RxR
teacher aims at a point on the reference path, not at the goal.
:func:`attach_goal_offsets` puts the goal in the frame of the planner's position features: x ahead
of the agent, y to its left.
"""

from __future__ import annotations

import numpy as np
from tqdm.auto import tqdm

from dgnav.agent.graph_inputs import to_agent_frame, token_positions
from dgnav.agent.teacher import GeodesicTeacher
from dgnav.errors import ConfigError, DatasetError
from dgnav.model.batch import StepRecord
from dgnav.train.relabel import recover_heading


def ghost_goal_distances(teacher: GeodesicTeacher, record: StepRecord, heading_rad: float) -> np.ndarray:
    """(G,) float32: the geodesic distance (m) from each ghost of ``record`` to the teacher's goal,
    for the agent at ``record.position_xy`` facing ``heading_rad``; inf where unreachable."""
    ghosts = token_positions(record, record.position_xy, heading_rad)[record.num_visited:]  # (G, 2)
    return np.array([teacher.distance_m(xy) for xy in ghosts], np.float32)


def goal_offset_m(position_xy, heading_rad: float, goal_xy) -> np.ndarray:
    """(2,) float32: the goal in the agent's frame (m), x ahead and y to the left, as
    :func:`~dgnav.model.goal_head.token_offsets_m` places tokens."""
    return to_agent_frame(position_xy, heading_rad, goal_xy)


def _labelled_poses(bench, dataset: str, split: str, rollouts: list[dict], desc: str, progress: bool,
                    episodes=None):
    """Per rollout: (rollout, its episode, its goal, [(record index, record, heading) per labelled
    record]). The goal is the rollout's ``goal_xy`` (relabelled steps) or its episode's; the episodes
    are ``episodes`` or, by default, the benchmark split's."""
    episodes = {str(e.episode_id): e for e in (bench.episodes(dataset, split) if episodes is None else episodes)}
    for r in tqdm(rollouts, desc=desc, disable=not progress):
        source = r["episode_id"].split("#")[0]  # relabelled steps: "<episode>#relabel<n>"
        e = episodes.get(source)
        if e is None:
            raise DatasetError(f"rollout {r['episode_id']}: no {split} episode {source!r} in {dataset}")
        records = r["records"]
        if any(rec.position_xy is None for rec in records):
            raise DatasetError(f"rollout {r['episode_id']}: recorded without the agent's positions; collect "
                               f"the rollouts again for the goal's distances and place")
        positions = np.array([rec.position_xy for rec in records], float)
        poses = [(k, rec, rec.heading_rad if rec.heading_rad is not None else
                  recover_heading(rec, positions[:k + 1], e.start_heading_rad))
                 for k, rec in enumerate(records) if rec.label >= 0]
        yield r, e, r.get("goal_xy", e.goal_xy), poses


def attach_goal_distances(bench, dataset: str, rollouts: list[dict], progress: bool = True, episodes=None) -> None:
    """Set ``rollout["ghost_goal_m"]``: per record, :func:`ghost_goal_distances` (None where the
    record has no label). The goal is the rollout's ``goal_xy`` (relabelled steps) or its episode's
    (from ``episodes``, default the benchmark's train split)."""
    if dataset != "R2R_CE":
        raise ConfigError(f"soft targets need the geodesic ('spl') teacher of R2R_CE, not {dataset!r}")
    for r, e, goal, poses in _labelled_poses(bench, dataset, "train", rollouts, "ghost goal distances", progress,
                                             episodes):
        teacher = GeodesicTeacher(bench.navmesh(e.scene_id), goal)
        out = [None] * len(r["records"])
        for k, rec, heading in poses:
            out[k] = ghost_goal_distances(teacher, rec, heading)
        r["ghost_goal_m"] = out


def attach_goal_offsets(bench, dataset: str, split: str, rollouts: list[dict], progress: bool = True,
                        episodes=None) -> None:
    """Set ``rollout["goal_offset_m"]``: per record, :func:`goal_offset_m` at its pose (None where the
    record has no label), for the rollouts of ``split`` (episodes from ``episodes``, default the split's)."""
    for r, _, goal, poses in _labelled_poses(bench, dataset, split, rollouts, f"goal offsets ({split})", progress,
                                             episodes):
        out = [None] * len(r["records"])
        for k, rec, heading in poses:
            out[k] = goal_offset_m(rec.position_xy, heading, goal)
        r["goal_offset_m"] = out
