import math

import numpy as np
import pytest

from dgnav.mapping.heatmap import (
    HeatmapConfig,
    OracleWaypoints,
    circular_nms,
    free_range_m,
    ground_truth_heatmap,
    polar_to_xy,
    render_heatmap,
    target_waypoints,
)
from dgnav.sim.navgraph import NavGraph
from dgnav.sim.navmesh import NavMesh


def graph_of(points):
    pts = np.asarray(points, float)
    return NavGraph("test_room", pts, np.zeros((0, 2), np.int64), tuple("free" for _ in pts))


def test_render_peak_wraps_in_angle():
    heat = render_heatmap(np.array([[0.0, 4.0]]))
    assert heat.shape == (120, 12) and heat.dtype == np.float32
    assert heat[0, 4] == pytest.approx(10.0)
    assert heat[119, 4] == pytest.approx(heat[1, 4])  # bin 119 is 1 bin from bin 0
    assert heat[60, 4] == 0.0 or heat[60, 4] < 1e-6


def test_targets_in_an_empty_room(empty_room):
    nav = NavMesh.from_scene(empty_room)
    # Agent at (2, 2) facing +x; nodes: 1 m ahead, 2 m to the left, one too far, one too near.
    graph = graph_of([(3.0, 2.0), (2.0, 4.0 - 0.25), (5.9, 2.0), (2.1, 2.0)])
    t = target_waypoints(nav, graph, (2.0, 2.0), 0.0)
    assert t.shape == (2, 2)
    assert t[0] == pytest.approx([0.0, 3.0])  # 1.0 m -> distance bin 3 (0.25 * 4)
    assert t[1][0] == pytest.approx(30.0)  # +90 deg -> angle bin 30


def test_one_target_per_sector_nearest_wins(empty_room):
    nav = NavMesh.from_scene(empty_room)
    graph = graph_of([(3.5, 2.0), (3.0, 2.02)])  # same direction, 1.5 m and 1.0 m
    t = target_waypoints(nav, graph, (2.0, 2.0), 0.0)
    assert len(t) == 1 and t[0][1] == pytest.approx(3.0, abs=0.01)


def test_heat_behind_a_wall_is_zeroed(room_with_wall):
    nav = NavMesh.from_scene(room_with_wall)  # wall at x = 2.95..3.05 up to y = 3
    free = free_range_m(nav, (2.0, 1.0), 0.0)
    assert free[0] < 0.85  # ahead the wall (minus the agent's clearance) comes first
    assert free[30] > 1.5  # to the left the room is open for more than 1.5 m
    heat = render_heatmap(np.array([[0.0, 8.0]]), free)
    assert heat[0, 8] == 0.0


def test_nms_keeps_separated_peaks():
    heat = render_heatmap(np.array([[0.0, 3.0], [2.0, 3.0], [40.0, 6.0], [118.0, 5.0]]))
    peaks = circular_nms(heat, threshold=5.0)  # ignore Gaussian tails left outside the boxes
    kept = {(a, d) for a, d, _ in peaks}
    assert (40, 6) in kept
    # Bins 0, 2 and 118 lie within +-7 angle bins of each other (wrapping): only one survives.
    assert len([p for p in kept if p[0] in (0, 2, 118)]) == 1
    assert len(peaks) <= 5


def test_oracle_candidates_land_on_graph_nodes(empty_room):
    nav = NavMesh.from_scene(empty_room)
    nodes = [(3.0, 2.0), (2.0, 3.5), (1.0, 1.0)]
    oracle = OracleWaypoints(nav, graph_of(nodes))
    angles, dists = oracle.candidates((2.0, 2.0), 0.3)
    assert len(angles) == 3
    pts = polar_to_xy((2.0, 2.0), 0.3, angles, dists)
    for p in pts:  # each within one bin (3 deg / 0.25 m) of a node
        assert min(np.linalg.norm(np.asarray(nodes) - p, axis=1)) < 0.25 + 3.5 * math.radians(3)


def test_ground_truth_on_a_generated_house():
    from dgnav.sim.floorplan import generate_house
    from dgnav.sim.navgraph import build_navgraph

    spec = generate_house(3)
    nav = NavMesh.from_scene(spec)
    graph = build_navgraph(spec, nav)
    heat = ground_truth_heatmap(nav, graph, graph.nodes[5], 0.0)
    assert 0 < heat.max() <= 10.0 and len(circular_nms(heat)) >= 1
    assert HeatmapConfig().bin_to_polar(30, 3)[1] == pytest.approx(1.0)


def test_a_node_beyond_the_last_bin_centre_is_put_in_the_last_bin(empty_room):
    """Nodes are targets up to 3.25 m, distance bins end at 3.0 m (bin 11): a node 3.2 m ahead is bin 11,
    not 11.8 (a bump centred outside the map)."""
    t = target_waypoints(NavMesh.from_scene(empty_room), graph_of([(5.2, 2.0)]), (2.0, 2.0), 0.0)
    assert t.tolist() == [[0.0, 11.0]]


def test_the_bump_has_sigma_one_angle_bin_and_two_distance_bins():
    heat = render_heatmap(np.array([[10.0, 5.0]]))
    assert heat[10, 5] == pytest.approx(10.0)
    assert heat[11, 5] == pytest.approx(10.0 * math.exp(-0.5), rel=1e-6)  # 1 angle bin = 1 sigma
    assert heat[10, 7] == pytest.approx(10.0 * math.exp(-0.5), rel=1e-6)  # 2 distance bins = 1 sigma
    assert heat[12, 5] == pytest.approx(10.0 * math.exp(-2.0), rel=1e-6)


def test_nms_suppresses_plus_minus_7_angle_and_5_distance_bins_inclusive():
    heat = np.zeros((120, 12))
    heat[20, 0], heat[20, 5], heat[20, 6] = 9.0, 8.0, 7.0  # 5 distance bins from the first: suppressed; 6: kept
    heat[27, 11], heat[28, 11] = 6.0, 5.0  # 7 angle bins from the second: suppressed; 8: kept
    assert circular_nms(heat) == [(20, 0, 9.0), (20, 6, 7.0), (28, 11, 5.0)]


def test_nms_peaks_must_exceed_the_threshold():
    assert circular_nms(np.zeros((120, 12))) == []  # an empty map has no candidates
    heat = np.zeros((120, 12))
    heat[3, 3] = 5.0
    assert circular_nms(heat, threshold=5.0) == [] and circular_nms(heat, threshold=4.9) == [(3, 3, 5.0)]


def test_match_waypoints_counts_a_pair_at_exactly_the_radius():
    from dgnav.mapping.heatmap import match_waypoints

    assert match_waypoints([(0.0, 0.0)], [(0.5, 0.0)], radius_m=0.5) == (1, [0.5])
    assert match_waypoints([(0.0, 0.0)], [(0.5001, 0.0)], radius_m=0.5) == (0, [])
