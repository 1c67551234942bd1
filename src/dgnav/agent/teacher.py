"""Teachers (docs/design.md 2.5), used for imitation labels and upper bounds.

``GeodesicTeacher`` is the R2R "spl" policy; ``ReferencePathTeacher`` the RxR "ndtw" policy.

At a planning step: STOP if the agent's geodesic distance to the goal is below
``stop_radius_m`` (1.5 m), else choose the ghost whose position is geodesically closest to the
goal (a ghost off the navigable space is snapped to the nearest navigable cell within 0.5 m;
one with no such cell is never chosen). With no reachable ghost it stops.

Its stop score for a visited node is 1 / (1 + d) with d the node's geodesic distance to the
goal, so "the visited node with the highest stop probability" is the closest one.
"""

from __future__ import annotations

import math

import numpy as np

from dgnav.mapping.topo_graph import TopoGraph
from dgnav.sim.navmesh import NavMesh


class GeodesicTeacher:
    def __init__(self, navmesh: NavMesh, goal_xy, stop_radius_m: float = 1.5):
        self.navmesh = navmesh
        self.goal = np.asarray(goal_xy, float)
        self.stop_radius_m = stop_radius_m

    def distance_m(self, xy) -> float:
        """Geodesic distance to the goal (fast-marching estimate); snaps points off the navmesh."""
        p = np.asarray(xy, float)
        if not self.navmesh.is_navigable(p):
            p = self.navmesh.snap(p)
            if p is None:
                return math.inf
        return self.navmesh.distance_to_goal(p, self.goal)

    def ghost_distances(self, graph: TopoGraph) -> dict[int, float]:
        return {g: self.distance_m(graph.ghosts[g].position) for g in graph.ghost_ids()}

    def stop_score(self, xy) -> float:
        return 1.0 / (1.0 + self.distance_m(xy))

    def choose(self, graph: TopoGraph, position) -> int | None:
        """The teacher's action: a ghost id, or None for STOP."""
        return self.choose_among(position, {g: graph.ghosts[g].position for g in graph.ghost_ids()})

    def choose_among(self, position, ghosts_xy: dict[int, tuple[float, float]]) -> int | None:
        """:meth:`choose` with the ghosts given as id -> position (world frame, m), no graph needed
        (relabelling recorded steps for another goal, :mod:`dgnav.train.relabel`)."""
        if self.distance_m(position) < self.stop_radius_m:
            return None
        reachable = {g: d for g, d in ((g, self.distance_m(xy)) for g, xy in ghosts_xy.items()) if math.isfinite(d)}
        if not reachable:
            return None
        return min(reachable, key=lambda g: (reachable[g], g))

    def decide(self, graph: TopoGraph, current: int, position, heading_rad: float = 0.0,
               observation=None) -> tuple[int | None, float]:
        """The map agent's policy interface: (ghost id or None for STOP, stop score of ``current``)."""
        return self.choose(graph, position), self.stop_score(position)


class ReferencePathTeacher(GeodesicTeacher):
    """The "ndtw" policy (RxR): follow the reference path, not just the goal.

    Progress is the index of the reference point nearest the agent, never moving backwards.
    The sub-goal is the reference point ``lookahead_m`` of path length beyond it (the goal at
    the end); the teacher chooses the ghost geodesically nearest the sub-goal and stops as
    the geodesic teacher does (within ``stop_radius_m`` of the goal), once the rest of the path
    is shorter than the lookahead.
    """

    def __init__(self, navmesh: NavMesh, goal_xy, reference_xy, stop_radius_m: float = 1.5,
                 lookahead_m: float = 3.0):
        super().__init__(navmesh, goal_xy, stop_radius_m)
        self.reference = np.asarray(reference_xy, float).reshape(-1, 2)
        seg = np.linalg.norm(np.diff(self.reference, axis=0), axis=1)
        self.arc_m = np.concatenate([[0.0], np.cumsum(seg)])  # path length at each reference point
        self.lookahead_m = lookahead_m
        self.progress = 0

    def subgoal(self, position) -> np.ndarray:
        d = np.linalg.norm(self.reference[self.progress:] - np.asarray(position, float), axis=1)
        self.progress += int(np.argmin(d))
        k = int(np.searchsorted(self.arc_m, self.arc_m[self.progress] + self.lookahead_m))
        return self.reference[min(k, len(self.reference) - 1)]

    def choose(self, graph: TopoGraph, position) -> int | None:
        target = self.subgoal(position)
        near_end = self.arc_m[-1] - self.arc_m[self.progress] <= self.lookahead_m
        if near_end and self.distance_m(position) < self.stop_radius_m:
            return None
        best, best_d = None, math.inf
        for g in graph.ghost_ids():
            p = np.asarray(graph.ghosts[g].position, float)
            if not self.navmesh.is_navigable(p):
                p = self.navmesh.snap(p)
                if p is None:
                    continue
            d = self.navmesh.distance_to_goal(p, target)
            if d < best_d:
                best, best_d = g, d
        return best


def make_teacher(policy: str, navmesh: NavMesh, episode, reference_xy=None) -> GeodesicTeacher:
    """"spl" (R2R) or "ndtw" (RxR, along ``reference_xy`` or the episode's reference path)."""
    if policy == "spl":
        return GeodesicTeacher(navmesh, episode.goal_xy)
    if policy == "ndtw":
        ref = episode.reference_path_xy if reference_xy is None else reference_xy
        return ReferencePathTeacher(navmesh, episode.goal_xy, ref)
    raise ValueError(f"unknown teacher policy {policy!r}; choose 'spl' or 'ndtw'")
