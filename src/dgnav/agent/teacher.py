"""The geodesic teacher ("spl" policy, DESIGN.md 2.5), used for imitation labels and upper bounds.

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
        if self.distance_m(position) < self.stop_radius_m:
            return None
        dist = self.ghost_distances(graph)
        reachable = {g: d for g, d in dist.items() if math.isfinite(d)}
        if not reachable:
            return None
        return min(reachable, key=lambda g: (reachable[g], g))

    def decide(self, graph: TopoGraph, current: int, position, heading_rad: float = 0.0,
               observation=None) -> tuple[int | None, float]:
        """The map agent's policy interface: (ghost id or None for STOP, stop score of ``current``)."""
        return self.choose(graph, position), self.stop_score(position)
