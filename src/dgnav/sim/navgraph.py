"""Navigation graph of a scene, the analogue of Matterport3D's connectivity graph.

Nodes: door centres and corridor-junction centres first, then points spread over navigable
space by greedy Poisson-disc sampling (no two closer than ``min_spacing_m``; candidates are
preferred where the clearance to obstacles is large). Edges join nodes at most
``max_edge_m`` apart whose straight segment is navigable. If the result is not connected,
components are joined along geodesic shortest paths (their corners become nodes).

It gives waypoint-predictor ground truth (neighbours within 0.25-3.25 m) and reference paths.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, dijkstra
from scipy.spatial import cKDTree

from dgnav.errors import ConfigError, SceneError
from dgnav.sim.navmesh import NavMesh
from dgnav.sim.scene_spec import SceneSpec


@dataclass(frozen=True)
class NavGraphConfig:
    min_spacing_m: float = 1.2
    door_spacing_m: float = 0.6
    max_edge_m: float = 3.2
    min_clearance_m: float = 0.35
    candidate_step_m: float = 0.3
    follow_margin_m: float = 0.1

    def __post_init__(self):
        for name in ("min_spacing_m", "door_spacing_m", "max_edge_m", "min_clearance_m", "candidate_step_m"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"NavGraphConfig.{name} must be positive")
        if self.follow_margin_m < 0:
            raise ConfigError("NavGraphConfig.follow_margin_m must be >= 0")
        if self.max_edge_m <= self.min_spacing_m:
            raise ConfigError("NavGraphConfig.max_edge_m must exceed min_spacing_m")


@dataclass(frozen=True)
class NavGraph:
    """Nodes (N, 2) in metres, undirected edges (E, 2) with i < j, node kinds (N,)."""

    scene_id: str
    nodes: np.ndarray
    edges: np.ndarray
    kinds: tuple[str, ...]  # "door", "junction", "free" or "link"

    @property
    def num_nodes(self) -> int:
        return len(self.nodes)

    def edge_lengths(self) -> np.ndarray:
        return np.linalg.norm(self.nodes[self.edges[:, 0]] - self.nodes[self.edges[:, 1]], axis=1)

    def adjacency(self):
        """Symmetric sparse matrix of edge lengths (N, N)."""
        n, w = self.num_nodes, self.edge_lengths()
        rows = np.concatenate([self.edges[:, 0], self.edges[:, 1]])
        cols = np.concatenate([self.edges[:, 1], self.edges[:, 0]])
        return coo_matrix((np.concatenate([w, w]), (rows, cols)), shape=(n, n)).tocsr()

    def neighbours(self, i: int) -> np.ndarray:
        mask = (self.edges[:, 0] == i) | (self.edges[:, 1] == i)
        e = self.edges[mask]
        return np.where(e[:, 0] == i, e[:, 1], e[:, 0])

    def num_components(self) -> int:
        return int(connected_components(self.adjacency(), directed=False)[0])

    def shortest_node_path(self, a: int, b: int) -> list[int]:
        """Node ids of a shortest path on the graph from node a to node b."""
        _, pred = dijkstra(self.adjacency(), indices=a, return_predecessors=True)
        if a != b and pred[b] < 0:
            raise SceneError(f"scene {self.scene_id}: nav graph has no path {a} -> {b}")
        path = [b]
        while path[-1] != a:
            path.append(int(pred[path[-1]]))
        return path[::-1]

    def nearest_node(self, xy) -> int:
        return int(np.argmin(np.linalg.norm(self.nodes - np.asarray(xy, float), axis=1)))

    def to_json(self) -> str:
        return json.dumps({"scene_id": self.scene_id, "nodes": self.nodes.round(4).tolist(),
                           "edges": self.edges.tolist(), "kinds": list(self.kinds)},
                          sort_keys=True, separators=(",", ":"))

    @classmethod
    def from_json(cls, text: str) -> NavGraph:
        d = json.loads(text)
        return cls(d["scene_id"], np.asarray(d["nodes"], float).reshape(-1, 2),
                   np.asarray(d["edges"], np.int64).reshape(-1, 2), tuple(d["kinds"]))


def build_navgraph(spec: SceneSpec, navmesh: NavMesh, config: NavGraphConfig | None = None) -> NavGraph:
    """Build the navigation graph of ``spec`` (deterministic from the scene's seed).

    Nodes and edges keep ``config.follow_margin_m`` of extra clearance (a navmesh for a wider
    agent), so a discrete-action agent can follow every edge despite its 15 deg headings.
    """
    cfg = config or NavGraphConfig()
    navmesh = navmesh.with_margin(cfg.follow_margin_m)
    rng = np.random.default_rng([spec.seed, spec.attempt, 7])
    fixed, kinds = [], []
    for door in spec.doors:
        fixed.append(door.center)
        kinds.append("door")
    for junction in spec.junctions:
        fixed.append(junction.position)
        kinds.append("junction")
    nodes = []
    for xy, kind in zip(fixed, kinds):
        snapped = navmesh.snap(xy, 0.3)
        if snapped is not None:
            nodes.append((snapped, kind))
    nodes = _poisson_fill(navmesh, [n for n, _ in nodes], rng, cfg, [k for _, k in nodes])
    points = np.array([p for p, _ in nodes])
    kinds = [k for _, k in nodes]
    edges = _visible_pairs(navmesh, points, cfg.max_edge_m)
    points, kinds, edges = _join_components(navmesh, points, kinds, edges)
    return NavGraph(spec.scene_id, points, edges, tuple(kinds))


def _poisson_fill(navmesh: NavMesh, fixed, rng, cfg: NavGraphConfig, fixed_kinds):
    """Greedy Poisson-disc sampling: visit candidates by decreasing clearance (random among
    equals) and keep those at least ``min_spacing_m`` from kept nodes (``door_spacing_m`` from
    door nodes, so corridors with many doors still get nodes down their middle)."""
    g = navmesh.grid
    clearance = ndimage.distance_transform_edt(~navmesh.occupied) * g.cell_m
    score = np.where(navmesh.navigable, clearance, -1.0)
    step = max(1, int(round(cfg.candidate_step_m / g.cell_m)))
    # One candidate per step x step block: the cell with the largest clearance in it.
    bx, by = -(-g.nx // step), -(-g.ny // step)
    padded = np.full((bx * step, by * step), -1.0)
    padded[: g.nx, : g.ny] = score
    blocks = padded.reshape(bx, step, by, step).transpose(0, 2, 1, 3).reshape(bx, by, step * step)
    best = blocks.argmax(axis=2)  # (bx, by)
    best_score = np.take_along_axis(blocks, best[..., None], axis=2)[..., 0]
    bi, bj = np.nonzero(best_score >= cfg.min_clearance_m)
    ci = bi * step + best[bi, bj] // step
    cj = bj * step + best[bi, bj] % step
    pts = g.centers(ci, cj)
    order = np.lexsort((rng.random(len(pts)), -clearance[ci, cj]))
    accepted = [np.asarray(p, float) for p in fixed]
    kinds = list(fixed_kinds)
    cell = cfg.min_spacing_m
    buckets: dict[tuple[int, int], list[tuple[np.ndarray, float]]] = {}

    def key(p):
        return (int(p[0] // cell), int(p[1] // cell))

    for p, kind in zip(accepted, kinds):
        buckets.setdefault(key(p), []).append((p, cfg.door_spacing_m if kind == "door" else cfg.min_spacing_m))
    for k in order:
        p = pts[k]
        kx, ky = key(p)
        near = [q for dx in (-1, 0, 1) for dy in (-1, 0, 1) for q in buckets.get((kx + dx, ky + dy), ())]
        if all(np.hypot(*(p - q)) >= radius for q, radius in near):
            accepted.append(p)
            kinds.append("free")
            buckets.setdefault((kx, ky), []).append((p, cfg.min_spacing_m))
    return list(zip(accepted, kinds))


def _visible_pairs(navmesh: NavMesh, points: np.ndarray, max_edge_m: float) -> np.ndarray:
    pairs = sorted(cKDTree(points).query_pairs(max_edge_m)) if len(points) > 1 else []
    keep = [(i, j) for i, j in pairs if navmesh.segment_navigable(points[i], points[j])]
    return np.array(keep, np.int64).reshape(-1, 2)


def _join_components(navmesh: NavMesh, points, kinds, edges, reach_m: float = 5.0):
    """Join graph components until the graph is connected.

    A component is joined to the rest by the shortest navigable straight segment within
    ``reach_m`` if there is one, else along the geodesic path to the nearest node (whose
    corners become "link" nodes).
    """
    for _ in range(len(points)):
        n = len(points)
        adj = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
        n_comp, labels = connected_components(adj, directed=False)
        if n_comp <= 1:
            break
        smallest = np.bincount(labels).argmin()
        inside, outside = np.flatnonzero(labels == smallest), np.flatnonzero(labels != smallest)
        new = _shortest_visible_link(navmesh, points, inside, outside, reach_m)
        if new is None:
            field = navmesh.distance_field(points[inside[0]])  # geodesics are symmetric
            members = outside
            i, j = navmesh.grid.cell_of(points[members])
            d = field[i, j]
            if not np.isfinite(d.min()):
                raise SceneError(f"scene {navmesh.scene_id}: nav graph node "
                                 f"{points[inside[0]].tolist()} is unreachable")
            target = int(members[int(np.argmin(d))])
            path = navmesh.shortest_path(points[inside[0]], points[target])
            ids = [int(inside[0])]
            for q in path[1:-1]:
                points = np.vstack([points, q])
                kinds = kinds + ["link"]
                ids.append(len(points) - 1)
            ids.append(target)
            new = np.array([sorted(e) for e in zip(ids[:-1], ids[1:])], np.int64)
        edges = np.unique(np.vstack([edges, new]), axis=0)
    n = len(points)
    adj = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    if connected_components(adj, directed=False)[0] > 1:
        raise SceneError(f"scene {navmesh.scene_id}: could not connect the navigation graph")
    return points, kinds, edges


def _shortest_visible_link(navmesh, points, inside, outside, reach_m):
    """The shortest navigable segment (1, 2) from a node in ``inside`` to one in ``outside``."""
    tree = cKDTree(points[outside])
    pairs = []
    for i in inside:
        for j in tree.query_ball_point(points[i], reach_m):
            pairs.append((float(np.linalg.norm(points[i] - points[outside[j]])), int(i), int(outside[j])))
    for _, i, j in sorted(pairs):
        if navmesh.segment_navigable(points[i], points[j]):
            return np.array([sorted((i, j))], np.int64)
    return None
