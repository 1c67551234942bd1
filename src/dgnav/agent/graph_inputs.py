"""The planner's view of the map at one step: a :class:`~dgnav.model.batch.StepRecord`.

Tokens: [STOP, visited nodes by id, ghosts by id]. Position features per token (docs/design.md 2.5),
relative to the agent's pose: sin / cos of the bearing to the token relative to the heading,
sin / cos of the relative elevation (0 on a single floor), Euclidean distance / 30, path
distance from the current node / 30 (the planner distance matrix), step id / 10 (the step a
visited node was reached; 0 for ghosts). The STOP token's features are zero, and so are its
distances.
"""

from __future__ import annotations

import numpy as np

from dgnav.mapping.topo_graph import TopoGraph
from dgnav.model.batch import NUM_VIEWS, StepRecord

DIST_SCALE_M = 30.0
MAX_DIST_M = 100.0  # unreachable pairs (should not happen on a connected map) are clipped here


def step_record(graph: TopoGraph, current: int, position, heading_rad: float, label: int = -1) -> StepRecord:
    """The record of the map as the planner sees it from visited node ``current``."""
    v = graph.num_visited
    ids = graph.ghost_ids()
    pos = np.concatenate([graph.visited_positions(), graph.ghost_positions()])  # (V + G, 2)
    d = np.minimum(graph.distance_matrix(), MAX_DIST_M)  # (V + G, V + G)
    n = 1 + len(pos)
    dist = np.zeros((n, n), np.float32)
    dist[1:, 1:] = d
    rel = pos - np.asarray(position, float)
    bearing = np.arctan2(rel[:, 1], rel[:, 0]) - heading_rad
    feats = np.zeros((n, 7), np.float32)
    feats[1:, 0], feats[1:, 1] = np.sin(bearing), np.cos(bearing)
    feats[1:, 2], feats[1:, 3] = 0.0, 1.0  # elevation: one floor
    feats[1:, 4] = np.linalg.norm(rel, axis=1) / DIST_SCALE_M
    feats[1:, 5] = d[current] / DIST_SCALE_M
    feats[1:1 + v, 6] = np.arange(v) / 10.0
    sources = [[node * NUM_VIEWS + view for node, view in graph.ghosts[g].sources] for g in ids]
    return StepRecord(v, ids, sources, feats, dist, label)


def token_polar(record: StepRecord) -> tuple[np.ndarray, np.ndarray]:
    """(bearing_rad, distance_m), each (P + G,): where the visited nodes and ghosts of ``record``
    lie relative to the agent's pose, read back from the position features :func:`step_record` wrote."""
    f = record.pos_features[1:]
    return np.arctan2(f[:, 0], f[:, 1]).astype(float), f[:, 4].astype(float) * DIST_SCALE_M


def token_positions(record: StepRecord, position, heading_rad: float) -> np.ndarray:
    """(P + G, 2) world positions (m) of the visited nodes and ghosts of ``record``, for the agent
    at ``position`` facing ``heading_rad`` (the inverse of :func:`step_record`'s features)."""
    bearing, dist = token_polar(record)
    angle = heading_rad + bearing
    return np.asarray(position, float) + np.stack([dist * np.cos(angle), dist * np.sin(angle)], -1)


def to_agent_frame(position, heading_rad: float, point_xy) -> np.ndarray:
    """(2,) float32: ``point_xy`` in the frame of an agent at ``position`` facing ``heading_rad`` (m):
    x ahead, y to the left, the frame of the position features."""
    dx, dy = np.asarray(point_xy, float) - np.asarray(position, float)
    c, s = np.cos(heading_rad), np.sin(heading_rad)
    return np.array([c * dx + s * dy, -s * dx + c * dy], np.float32)


def label_of(record: StepRecord, ghost_id: int | None) -> int:
    """Token index of an action in ``record`` (0 = STOP)."""
    if ghost_id is None:
        return 0
    return 1 + record.num_visited + record.ghost_ids.index(ghost_id)
