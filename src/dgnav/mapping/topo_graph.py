"""TopoGraph: the online topological map of visited nodes and ghost (frontier) nodes.

Update rule (docs/design.md 2.1 step 4), for every predicted waypoint candidate p seen from the
current visited node c, with merge threshold gamma_t:

1. if the nearest visited node v has |p - v| <= gamma_t, p is *localized* to v: edge c - v;
2. else if the nearest ghost g has |p - mean(g)| <= gamma_t, p is *merged* into g: g keeps
   the list of positions, their mean, the feature sum and count, and c joins its fronts;
3. else p becomes a new ghost whose only front is c.

Choosing a ghost consumes it: it becomes a visited node at the position actually reached.
Distances for the planner's tokens (docs/design.md 2.2): node-node = shortest path on the visited
graph; node-ghost = min over the ghost's fronts f of path(node, f) + |f - ghost|;
ghost-ghost = min over fronts f1, f2 of |g1 - f1| + path(f1, f2) + |f2 - g2|.

Positions are (x, y) metres in the floor frame. Features are optional numpy vectors (the
model side fills them); this module imports no torch. Nearest-node queries are vectorised
over arrays of positions, so an update costs O(V + G) per candidate; the distance matrix costs
O((V + G) * F) beyond the visited graph's Dijkstra, F the total number of ghost fronts.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from dgnav.errors import DgnavError


@dataclass
class Ghost:
    ghost_id: int
    positions: list[np.ndarray]
    fronts: list[int]  # visited node ids that saw it
    feature_sum: np.ndarray | None = None
    count: int = 0
    sources: list = field(default_factory=list)  # per merged candidate, what produced it (e.g. (node, view))

    _mean: tuple[int, np.ndarray] | None = field(default=None, repr=False, compare=False)  # (count, mean)

    @property
    def position(self) -> np.ndarray:
        """The mean of the merged positions (2,), kept until another is merged in (positions only grow)."""
        if self._mean is None or self._mean[0] != len(self.positions):
            self._mean = (len(self.positions), np.mean(self.positions, axis=0))
        return self._mean[1].copy()

    @property
    def feature(self) -> np.ndarray | None:
        return None if self.feature_sum is None else self.feature_sum / max(self.count, 1)


@dataclass
class UpdateSummary:
    localized: int = 0
    merged: int = 0
    created: int = 0
    new_ghost_ids: list[int] = field(default_factory=list)


class TopoGraph:
    """Visited nodes (ids 0, 1, ... in visiting order) and ghosts (ids never reused)."""

    def __init__(self):
        self._visited_pos: list[np.ndarray] = []
        self.visited_features: list[np.ndarray | None] = []
        self.stop_probs: list[float] = []
        self.edges: set[tuple[int, int]] = set()
        self.ghosts: dict[int, Ghost] = {}
        self._next_ghost = 0
        self._paths: tuple | None = None  # (sizes, distances, predecessors): _shortest_paths

    # --- sizes and positions -----------------------------------------------------------

    @property
    def num_visited(self) -> int:
        return len(self._visited_pos)

    @property
    def num_ghosts(self) -> int:
        return len(self.ghosts)

    @property
    def num_nodes(self) -> int:
        """N_node: visited plus ghost nodes."""
        return self.num_visited + self.num_ghosts

    def visited_positions(self) -> np.ndarray:
        return np.array(self._visited_pos, float).reshape(-1, 2)

    def ghost_ids(self) -> list[int]:
        return sorted(self.ghosts)

    def ghost_positions(self) -> np.ndarray:
        return np.array([self.ghosts[g].position for g in self.ghost_ids()], float).reshape(-1, 2)

    # --- building ----------------------------------------------------------------------

    def add_visited(self, position, feature=None, link_to: int | None = None) -> int:
        """Add the agent's current position as a visited node, linked to ``link_to``."""
        node = self.num_visited
        self._visited_pos.append(np.asarray(position, float).reshape(2).copy())
        self.visited_features.append(None if feature is None else np.asarray(feature, float))
        self.stop_probs.append(0.0)
        if link_to is not None:
            self._link(node, link_to)
        return node

    def _link(self, a: int, b: int) -> None:
        if a != b:
            if not (0 <= a < self.num_visited and 0 <= b < self.num_visited):
                raise DgnavError(f"TopoGraph: no visited node {a} or {b}")
            self.edges.add((min(a, b), max(a, b)))

    def update(self, current: int, candidates, gamma_m: float, features=None, sources=None) -> UpdateSummary:
        """Insert waypoint candidates (K, 2) seen from visited node ``current`` (see module doc).

        ``features`` (K, F) are summed into the ghosts; ``sources`` (K items, e.g. (node, view)
        pairs) are appended to the ghosts' ``sources`` lists."""
        if not 0 <= current < self.num_visited:
            raise DgnavError(f"TopoGraph.update: no visited node {current}")
        if gamma_m <= 0:
            raise DgnavError(f"TopoGraph.update: gamma must be positive, got {gamma_m}")
        cands = np.asarray(candidates, float).reshape(-1, 2)
        feats = None if features is None else np.asarray(features, float).reshape(len(cands), -1)
        summary = UpdateSummary()
        visited = self.visited_positions()  # (V, 2); update() adds no visited node
        ids = self.ghost_ids()
        ghost_pos = self.ghost_positions()  # (G, 2), kept in step with merges and creations
        for k, p in enumerate(cands):
            d_v = np.linalg.norm(visited - p, axis=1)
            v = int(np.argmin(d_v))
            if d_v[v] <= gamma_m:
                self._link(current, v)
                summary.localized += 1
                continue
            if ids:
                d_g = np.linalg.norm(ghost_pos - p, axis=1)
                g = int(np.argmin(d_g))
                if d_g[g] <= gamma_m:
                    ghost = self.ghosts[ids[g]]
                    ghost.positions.append(p.copy())
                    ghost_pos[g] = ghost.position
                    if sources is not None:
                        ghost.sources.append(sources[k])
                    if current not in ghost.fronts:
                        ghost.fronts.append(current)
                    if feats is not None:
                        previous = 0.0 if ghost.feature_sum is None else ghost.feature_sum
                        ghost.feature_sum = previous + feats[k]
                        ghost.count += 1
                    summary.merged += 1
                    continue
            gid = self._next_ghost
            self._next_ghost += 1
            self.ghosts[gid] = Ghost(gid, [p.copy()], [current],
                                     None if feats is None else feats[k].copy(), 0 if feats is None else 1,
                                     [] if sources is None else [sources[k]])
            ids.append(gid)  # ghost ids only grow, so the list stays sorted
            ghost_pos = np.vstack([ghost_pos, p])
            summary.created += 1
            summary.new_ghost_ids.append(gid)
        return summary

    def consume_ghost(self, ghost_id: int, reached_position, came_from: int, feature=None) -> int:
        """Remove a chosen ghost; the position reached becomes a visited node linked to ``came_from``."""
        if ghost_id not in self.ghosts:
            raise DgnavError(f"TopoGraph: no ghost {ghost_id}")
        del self.ghosts[ghost_id]
        return self.add_visited(reached_position, feature, link_to=came_from)

    def set_stop_prob(self, node: int, prob: float) -> None:
        self.stop_probs[node] = float(prob)

    # --- paths and distances -----------------------------------------------------------

    def _visited_graph(self):
        n = self.num_visited
        if not self.edges:
            return csr_matrix((n, n))
        e = np.array(sorted(self.edges))
        pos = self.visited_positions()
        w = np.linalg.norm(pos[e[:, 0]] - pos[e[:, 1]], axis=1)
        w = np.maximum(w, 1e-9)  # zero-length edges would vanish from the sparse matrix
        return csr_matrix((np.concatenate([w, w]), (np.concatenate([e[:, 0], e[:, 1]]),
                                                    np.concatenate([e[:, 1], e[:, 0]]))), shape=(n, n))

    def _shortest_paths(self) -> tuple[np.ndarray, np.ndarray]:
        """Dijkstra over the visited graph from every node: distances (V, V) and predecessors (V, V).
        Kept until a visited node or an edge is added (neither is ever removed, and visited positions
        are fixed); read-only (visited_distances hands out a copy). The matrix holds both directions
        of every edge, so the directed search is the undirected one, without scipy symmetrising the
        matrix first (85 against 245 us on a 15-node map)."""
        key = (self.num_visited, len(self.edges))
        if self._paths is None or self._paths[0] != key:
            self._paths = (key, *dijkstra(self._visited_graph(), directed=True, return_predecessors=True))
        return self._paths[1], self._paths[2]

    def visited_distances(self) -> np.ndarray:
        """Shortest-path distances (V, V) on the visited graph (inf if disconnected)."""
        if self.num_visited == 0:
            return np.zeros((0, 0))
        return self._shortest_paths()[0].copy()

    def shortest_node_path(self, a: int, b: int) -> list[int]:
        """Visited node ids along a shortest path from a to b."""
        pred = self._shortest_paths()[1][a]
        if a != b and pred[b] < 0:
            raise DgnavError(f"TopoGraph: no path between visited nodes {a} and {b}")
        path = [b]
        while path[-1] != a:
            path.append(int(pred[path[-1]]))
        return path[::-1]

    def distance_matrix(self) -> np.ndarray:
        """Pairwise distances (V + G, V + G) in token order [visited by id, ghosts by id]."""
        dvv = self.visited_distances()  # (V, V)
        ids = self.ghost_ids()
        g = len(ids)
        if g == 0:
            return dvv
        pos_v = self.visited_positions()
        fronts = np.array([f for gid in ids for f in self.ghosts[gid].fronts], np.int64)  # (F,) all ghosts' fronts
        counts = np.array([len(self.ghosts[gid].fronts) for gid in ids])  # (G,)
        owner = np.repeat(np.arange(g), counts)  # (F,) the ghost of each front
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]])  # (G,) each ghost's first front
        reach = np.linalg.norm(pos_v[fronts] - self.ghost_positions()[owner], axis=1)  # (F,) |ghost - front|
        dvg = np.minimum.reduceat(dvv[:, fronts] + reach[None, :], starts, axis=1)  # (V, G): node -> ghost
        dgg = np.minimum.reduceat(dvg.T[:, fronts] + reach[None, :], starts, axis=1)  # (G, G): via both fronts
        np.fill_diagonal(dgg, 0.0)
        return np.block([[dvv, dvg], [dvg.T, dgg]])

    # --- snapshot ----------------------------------------------------------------------

    def snapshot(self) -> dict:
        """A JSON-serialisable picture of the graph (for figures and records)."""
        return {
            "visited": self.visited_positions().round(4).tolist(),
            "edges": [list(e) for e in sorted(self.edges)],
            "stop_probs": [round(p, 6) for p in self.stop_probs],
            "ghosts": [{"id": g.ghost_id, "position": g.position.round(4).tolist(), "count": len(g.positions),
                        "fronts": list(g.fronts)} for g in (self.ghosts[i] for i in self.ghost_ids())],
        }
