"""Waypoint training data: config checks, pose sampling near graph nodes, and the top-5 metric."""

import math

import numpy as np
import pytest

from dgnav.errors import ConfigError
from dgnav.mapping.heatmap import HeatmapConfig, render_heatmap
from dgnav.mapping.waypoint_data import WaypointDataConfig, heatmap_metrics, sample_poses
from dgnav.sim.navmesh import NavMesh


def test_config_allows_zero_jitter_and_needs_input_px_to_divide_the_resolution():
    assert WaypointDataConfig(jitter_m=0.0).jitter_m == 0.0
    with pytest.raises(ConfigError, match="jitter_m"):
        WaypointDataConfig(jitter_m=-0.1)
    with pytest.raises(ConfigError, match="input_px"):
        WaypointDataConfig(input_px=24)  # 64 px renders: 24 does not divide them


class _Bench:
    """The two things sample_poses reads from a Benchmark: a navmesh and a graph's nodes."""

    def __init__(self, nav, nodes):
        self._nav, self.nodes, self.num_nodes = nav, np.asarray(nodes, float), len(nodes)

    def navmesh(self, scene_id):
        return self._nav

    def navgraph(self, scene_id):
        return self


def test_poses_lie_within_jitter_of_a_node_and_in_its_line_of_sight(room_with_wall):
    """One node 0.2 m left of the wall at x = 2.95..3.05 (y < 3): a jitter of 0.6 m reaches past
    the wall, but every pose is within 0.6 m of the node, navigable, and seen from it
    (so none is behind the wall); headings are in [-pi, pi]."""
    nav = NavMesh.from_scene(room_with_wall)
    node = np.array([2.75, 1.0])
    poses = sample_poses(_Bench(nav, [node]), "test_room", 200, 0.6, np.random.default_rng(0))
    assert poses.shape == (200, 3)
    assert np.all(np.linalg.norm(poses[:, :2] - node, axis=1) <= 0.6 + 1e-9)
    assert all(nav.is_navigable(p[:2]) and nav.segment_navigable(node, p[:2]) for p in poses)
    assert np.all(poses[:, 0] < 2.95) and np.all(np.abs(poses[:, 2]) <= math.pi)


def test_matched_frac_top5_divides_by_at_most_five_true_waypoints():
    """Seven well separated true waypoints, their own heatmap: NMS keeps 5 candidates, all matched.
    matched_frac = 5 / 7, matched_frac_top5 = 5 / min(7, 5) = 1, precision = 5 / 5."""
    c = HeatmapConfig()
    targets = np.full((1, 24, 2), np.nan)
    targets[0, :7] = [[a, 5] for a in (0, 17, 34, 51, 68, 85, 102)]
    heats = render_heatmap(targets[0, :7], None, c)[None]
    m = heatmap_metrics(heats, targets, c, threshold=5.0)
    assert m["matched_frac"] == pytest.approx(5 / 7) and m["matched_frac_top5"] == 1.0
    assert m["precision"] == 1.0 and m["candidates"] == 5.0 and m["true_waypoints"] == 7.0
