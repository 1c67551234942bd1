"""Waypoint heatmaps: ground truth from the navigation graph, circular NMS, oracle candidates.

A heatmap is (120 angle bins, 12 distance bins). Angle bin a covers relative angles around
a * 3 deg, counter-clockwise from the agent's heading (dgnav.sim.conventions); distance bin d
is centred at (d + 1) * 0.25 m, i.e. 0.25 ... 3.0 m.

Ground truth (docs/design.md 2.5, after ETPNav's CWP): the navigation-graph nodes 0.25-3.25 m from
the agent with a navigable straight line to it, at most one per angle sector (the nearest),
each a Gaussian bump (sigma 1 angle bin, 2 distance bins, wrapping in angle) with peak 10;
cells beyond the first obstacle along each angle bin's ray are zeroed.

NMS keeps at most 5 peaks, suppressing +-7 angle bins x +-5 distance bins around each.
This module is pure numpy (environment side); the network that predicts heatmaps lives in
``dgnav.mapping.waypoints``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dgnav.errors import ConfigError
from dgnav.sim.navgraph import NavGraph
from dgnav.sim.navmesh import NavMesh


@dataclass(frozen=True)
class HeatmapConfig:
    angle_bins: int = 120
    distance_bins: int = 12
    distance_step_m: float = 0.25
    min_distance_m: float = 0.25
    max_distance_m: float = 3.25
    sector_bins: int = 5  # at most one target per 5 angle bins (15 deg)
    sigma_angle_bins: float = 1.0
    sigma_distance_bins: float = 2.0
    peak: float = 10.0
    nms_angle_bins: int = 7
    nms_distance_bins: int = 5
    max_candidates: int = 5

    def __post_init__(self):
        if self.angle_bins < 4 or self.distance_bins < 1 or self.max_candidates < 1:
            raise ConfigError("HeatmapConfig needs angle_bins >= 4, distance_bins >= 1, max_candidates >= 1")
        if not 0 < self.min_distance_m < self.max_distance_m:
            raise ConfigError("HeatmapConfig needs 0 < min_distance_m < max_distance_m")

    @property
    def angle_step_rad(self) -> float:
        return 2 * math.pi / self.angle_bins

    def bin_to_polar(self, a, d):
        """Relative angle (rad, wrapped to (-pi, pi]) and distance (m) of bins (a, d)."""
        angle = np.asarray(a, float) * self.angle_step_rad
        return np.pi - np.mod(np.pi - angle, 2 * np.pi), (np.asarray(d, float) + 1) * self.distance_step_m


def polar_to_xy(position, heading_rad: float, angles_rad, distances_m) -> np.ndarray:
    """World points (K, 2) at relative angles / distances from an agent pose."""
    a = heading_rad + np.asarray(angles_rad, float)
    r = np.asarray(distances_m, float)
    return np.asarray(position, float) + np.stack([r * np.cos(a), r * np.sin(a)], axis=-1)


def target_waypoints(navmesh: NavMesh, graph: NavGraph, position, heading_rad: float,
                     config: HeatmapConfig | None = None) -> np.ndarray:
    """Ground-truth targets (K, 2) as (angle bin, distance bin) floats, one per sector."""
    c = config or HeatmapConfig()
    pos = np.asarray(position, float)
    offsets = graph.nodes - pos
    dist = np.linalg.norm(offsets, axis=1)
    near = np.flatnonzero((dist >= c.min_distance_m) & (dist <= c.max_distance_m))
    near = [k for k in near[np.argsort(dist[near])] if navmesh.segment_navigable(pos, graph.nodes[k])]
    taken, out = set(), []
    for k in near:  # nearest first
        rel = math.atan2(offsets[k, 1], offsets[k, 0]) - heading_rad
        a = (rel / c.angle_step_rad) % c.angle_bins
        sector = int(round(a)) % c.angle_bins // c.sector_bins
        if sector in taken:
            continue
        taken.add(sector)
        d = min(dist[k] / c.distance_step_m - 1, c.distance_bins - 1)
        out.append((a, d))
    return np.array(out, float).reshape(-1, 2)


def free_range_m(navmesh: NavMesh, position, heading_rad: float, config: HeatmapConfig | None = None,
                 step_m: float = 0.05) -> np.ndarray:
    """Per angle bin, how far (m) the ray from the agent stays navigable (up to the last bin)."""
    c = config or HeatmapConfig()
    pos = np.asarray(position, float)
    radii = np.arange(step_m, c.distance_bins * c.distance_step_m + 1e-9, step_m)
    angles = heading_rad + np.arange(c.angle_bins) * c.angle_step_rad
    pts = pos + radii[None, :, None] * np.stack([np.cos(angles), np.sin(angles)], axis=-1)[:, None, :]
    ok = navmesh.navigable_many(pts.reshape(-1, 2)).reshape(c.angle_bins, len(radii))
    blocked = ~ok
    first = np.where(blocked.any(axis=1), blocked.argmax(axis=1), len(radii))
    return np.where(first > 0, radii[np.maximum(first - 1, 0)], 0.0)


def render_heatmap(targets: np.ndarray, free_m: np.ndarray | None = None,
                   config: HeatmapConfig | None = None) -> np.ndarray:
    """Gaussian-smoothed heatmap (angle_bins, distance_bins) float32 from target bins (K, 2)."""
    c = config or HeatmapConfig()
    a = np.arange(c.angle_bins)[:, None]
    d = np.arange(c.distance_bins)[None, :]
    heat = np.zeros((c.angle_bins, c.distance_bins))
    for ta, td in np.asarray(targets, float).reshape(-1, 2):
        da = np.abs(a - ta)
        da = np.minimum(da, c.angle_bins - da)  # wrap in angle
        bump = np.exp(-0.5 * ((da / c.sigma_angle_bins) ** 2 + ((d - td) / c.sigma_distance_bins) ** 2))
        heat = np.maximum(heat, c.peak * bump)
    if free_m is not None:  # zero cells behind the first obstacle of each angle bin's ray
        centres = (np.arange(c.distance_bins) + 1) * c.distance_step_m
        heat[centres[None, :] > np.asarray(free_m)[:, None] + 1e-9] = 0.0
    return heat.astype(np.float32)


def ground_truth_heatmap(navmesh: NavMesh, graph: NavGraph, position, heading_rad: float,
                         config: HeatmapConfig | None = None) -> np.ndarray:
    """The training target of the waypoint predictor at one agent pose."""
    c = config or HeatmapConfig()
    return render_heatmap(target_waypoints(navmesh, graph, position, heading_rad, c),
                          free_range_m(navmesh, position, heading_rad, c), c)


def circular_nms(heat: np.ndarray, config: HeatmapConfig | None = None, threshold: float | None = 0.0):
    """Up to ``max_candidates`` peaks (angle bin, distance bin, value), strongest first.

    After taking a peak, the box of +-nms_angle_bins (wrapping) x +-nms_distance_bins is
    suppressed. Peaks must exceed ``threshold`` (None: no threshold).
    """
    c = config or HeatmapConfig()
    threshold = -np.inf if threshold is None else threshold
    h = np.array(heat, float, copy=True)
    na, nd = h.shape
    peaks = []
    for _ in range(c.max_candidates):
        k = int(np.argmax(h))
        a, d = divmod(k, nd)
        if not h[a, d] > threshold:
            break
        peaks.append((a, d, float(heat[a, d])))
        rows = np.arange(a - c.nms_angle_bins, a + c.nms_angle_bins + 1) % na
        h[np.ix_(rows, np.arange(max(0, d - c.nms_distance_bins), min(nd, d + c.nms_distance_bins + 1)))] = -np.inf
    return peaks


class OracleWaypoints:
    """Waypoint candidates straight from the ground truth (the ceiling of the waypoint metrics; tests).

    Not an upper bound for navigation: the ground truth is the nearest node of each sector, often
    0.25-0.5 m away, which the map then localizes to the current node (docs/design.md 2.1 step 2).

    Same interface as the learned predictor: ``candidates(position, heading_rad, ...)`` returns
    relative angles (rad) and distances (m) of at most ``max_candidates`` waypoints. Peaks below
    ``threshold_frac`` of the peak height (Gaussian tails left after suppression) are dropped.
    """

    def __init__(self, navmesh: NavMesh, graph: NavGraph, config: HeatmapConfig | None = None,
                 threshold_frac: float = 0.5):
        self.navmesh, self.graph, self.config = navmesh, graph, config or HeatmapConfig()
        self.threshold = threshold_frac * self.config.peak

    needs_observation = False

    def candidates(self, position, heading_rad: float, observation=None) -> tuple[np.ndarray, np.ndarray]:
        heat = ground_truth_heatmap(self.navmesh, self.graph, position, heading_rad, self.config)
        return peaks_to_polar(circular_nms(heat, self.config, threshold=self.threshold), self.config)


def peaks_to_polar(peaks, config: HeatmapConfig | None = None) -> tuple[np.ndarray, np.ndarray]:
    """NMS peaks [(a, d, value), ...] -> relative angles (rad) and distances (m)."""
    c = config or HeatmapConfig()
    return c.bin_to_polar(np.array([p[0] for p in peaks], float), np.array([p[1] for p in peaks], float))


def match_waypoints(pred_xy, true_xy, radius_m: float = 0.5) -> tuple[int, list[float]]:
    """Optimal one-to-one matching of predicted to true waypoints (Hungarian on distance).

    Returns (number of pairs within ``radius_m``, their distances in metres)."""
    from scipy.optimize import linear_sum_assignment

    p = np.asarray(pred_xy, float).reshape(-1, 2)
    t = np.asarray(true_xy, float).reshape(-1, 2)
    if len(p) == 0 or len(t) == 0:
        return 0, []
    cost = np.linalg.norm(p[:, None, :] - t[None, :, :], axis=2)  # (P, T)
    rows, cols = linear_sum_assignment(cost)
    d = cost[rows, cols]
    d = d[d <= radius_m]
    return int(len(d)), d.tolist()
