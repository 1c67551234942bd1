"""VLN-CE metrics, as pure functions of trajectories (numpy only).

Definitions (docs/design.md 2.5; Anderson et al. 2018, Ilharco et al. 2019), per episode:

* TL, trajectory length: sum of the lengths of the agent's steps.
* NE, navigation error: geodesic distance from the final position to the goal.
* SR, success: 1 if the agent called STOP with NE <= d_s (d_s = 3 m), else 0.
* OSR, oracle success: 1 if any visited position was within d_s of the goal (the same geodesic
  as NE; only positions within d_s in a straight line are queried, since no geodesic is shorter).
* SPL = SR * g / max(g, TL), g the start-goal geodesic distance.
* nDTW = exp(-DTW(P, R) / (|R| * d_s)), DTW computed exactly by dynamic programming over
  Euclidean point distances (the reference code uses fastdtw, an approximation).
* SDTW = SR * nDTW.

Points are (K, 2) or (K, 3) arrays in metres; :func:`episode_metrics` takes floor points (K, 2).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

SUCCESS_DISTANCE_M = 3.0


def path_length(points) -> float:
    """Total length of the polyline through ``points`` (K, D)."""
    p = np.asarray(points, float)
    if len(p) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def dtw(pred, ref) -> float:
    """Exact dynamic time warping distance between two point sequences.

    D(i, j) = |p_i - r_j| + min(D(i-1, j), D(i, j-1), D(i-1, j-1)), D(0, 0) = |p_0 - r_0|;
    returns D(n-1, m-1).
    """
    p, r = np.asarray(pred, float), np.asarray(ref, float)
    if len(p) == 0 or len(r) == 0:
        raise ValueError("dtw needs two non-empty point sequences")
    cost = np.linalg.norm(p[:, None, :] - r[None, :, :], axis=-1)  # (n, m)
    n, m = cost.shape
    acc = np.full((n + 1, m + 1), np.inf)
    acc[0, 0] = 0.0
    for i in range(1, n + 1):  # rows depend on the row above; columns on the left neighbour
        row, prev, c = acc[i], acc[i - 1], cost[i - 1]
        for j in range(1, m + 1):
            row[j] = c[j - 1] + min(prev[j], row[j - 1], prev[j - 1])
    return float(acc[n, m])


def ndtw(pred, ref, success_distance_m: float = SUCCESS_DISTANCE_M) -> float:
    """Normalised DTW in (0, 1]: exp(-DTW / (|ref| * d_s))."""
    return math.exp(-dtw(pred, ref) / (len(ref) * success_distance_m))


def sdtw(pred, ref, success: bool, success_distance_m: float = SUCCESS_DISTANCE_M) -> float:
    """Success-weighted normalised DTW."""
    return float(success) * ndtw(pred, ref, success_distance_m)


def spl(success: bool, shortest_m: float, path_m: float) -> float:
    """Success weighted by (normalised inverse) path length."""
    if not success:
        return 0.0
    return float(shortest_m / max(shortest_m, path_m)) if shortest_m > 0 else 1.0


def dedupe_consecutive(points) -> np.ndarray:
    """Drop points equal to their predecessor (turns in place). VLN-CE's nDTW measure does this to
    the agent's path only; :func:`episode_metrics` does it to the reference too, so |R| counts
    places, not actions (docs/design.md 8)."""
    p = np.asarray(points, float)
    if len(p) < 2:
        return p
    keep = np.concatenate([[True], np.any(np.abs(np.diff(p, axis=0)) > 1e-9, axis=1)])
    return p[keep]


def episode_metrics(trajectory, called_stop: bool, episode,
                    geodesic_fn: Callable[[np.ndarray, np.ndarray], float],
                    success_distance_m: float = SUCCESS_DISTANCE_M, reference_xy=None) -> dict[str, float]:
    """All metrics of one episode.

    ``trajectory``: the agent's positions (K, 2) in the floor frame, first the start.
    ``episode``: has ``goal_xy`` (2,), ``reference_path_xy`` (R, 2) and ``geodesic_distance_m``.
    ``geodesic_fn(a, b)``: geodesic distance between floor points (``inf`` if unreachable), for NE and
    for OSR's points alike (a faster estimate, such as the navmesh's fast-marching ``distance_to_goal``,
    runs about 0.1 m long near the goal and would count a near miss as a miss).
    ``reference_xy``: the path nDTW compares with; VLN-CE uses the dense ground-truth
    ``locations`` of ``{split}_gt.json.gz`` (one point per action). Default: the episode's
    (sparse) ``reference_path_xy``, which makes nDTW much lower for a dense trajectory.
    """
    traj = np.asarray(trajectory, float)
    if traj.ndim != 2 or traj.shape[1] != 2 or len(traj) == 0:
        raise ValueError(f"episode_metrics needs floor positions (K >= 1, 2), got shape {traj.shape}")
    goal = np.asarray(episode.goal_xy, float)
    points = dedupe_consecutive(traj)
    ne = float(geodesic_fn(points[-1], goal))
    # a geodesic is never shorter than the straight line, so only points within d_s of the goal
    # as the crow flies can be within d_s along the floor: the others need no geodesic query
    near = points[:-1][np.linalg.norm(points[:-1] - goal, axis=1) <= success_distance_m]
    distances = np.array([geodesic_fn(p, goal) for p in near] + [ne])
    success = bool(called_stop) and ne <= success_distance_m
    tl = path_length(traj)
    ref = episode.reference_path_xy if reference_xy is None else dedupe_consecutive(reference_xy)
    nd = ndtw(dedupe_consecutive(traj), ref, success_distance_m)
    return {
        "TL": tl,
        "NE": ne,
        "OSR": float(np.min(distances) <= success_distance_m),
        "SR": float(success),
        "SPL": spl(success, float(episode.geodesic_distance_m), tl),
        "nDTW": nd,
        "SDTW": float(success) * nd,
    }


#: our metric name -> VLN-CE's (habitat-lab's measure names, as VLN-CE's evaluation logs them)
VLNCE_KEYS = {"NE": "distance_to_goal", "SR": "success", "SPL": "spl", "nDTW": "ndtw", "SDTW": "sdtw",
              "TL": "path_length", "OSR": "oracle_success"}


def vlnce_metrics(metrics: dict[str, float]) -> dict[str, float]:
    """An episode's metrics (:func:`episode_metrics`) under VLN-CE's keys (:data:`VLNCE_KEYS`): same values,
    rates as fractions, distances in metres."""
    return {VLNCE_KEYS[k]: float(v) for k, v in metrics.items() if k in VLNCE_KEYS}
