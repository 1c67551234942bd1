import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, dijkstra
from scipy.spatial import cKDTree

from dgnav.sim.navgraph import NavGraph, _join_components, build_navgraph
from dgnav.sim.navmesh import NavMesh
from tests.conftest import built_house


@pytest.fixture(scope="module")
def house_graph():
    return built_house(3)


def test_graph_is_connected_and_edges_navigable(house_graph):
    _, nav, graph = house_graph
    assert graph.num_components() == 1
    assert nav.navigable_many(graph.nodes).all()
    for a, b in graph.edges:
        assert a < b
        assert nav.segment_navigable(graph.nodes[a], graph.nodes[b])


def test_node_spacing_and_coverage(house_graph):
    spec, nav, graph = house_graph
    free = [k for k, kind in enumerate(graph.kinds) if kind == "free"]
    d, _ = cKDTree(graph.nodes[free]).query(graph.nodes[free], k=2)
    assert d[:, 1].min() >= 1.2 - 1e-9  # Poisson-disc spacing
    assert 1.0 <= graph.edge_lengths().mean() <= 2.2
    i, j = np.nonzero(nav.navigable)
    dist, _ = cKDTree(graph.nodes).query(nav.grid.centers(i, j))
    assert np.percentile(dist, 95) < 1.5
    assert "door" in graph.kinds


def test_deterministic_and_json_round_trip(house_graph):
    spec, nav, graph = house_graph
    again = build_navgraph(spec, nav)
    assert np.array_equal(graph.nodes, again.nodes) and np.array_equal(graph.edges, again.edges)
    back = NavGraph.from_json(graph.to_json())
    assert np.allclose(back.nodes, graph.nodes, atol=1e-4)
    assert np.array_equal(back.edges, graph.edges) and back.kinds == graph.kinds


def test_shortest_node_path(house_graph):
    _, _, graph = house_graph
    path = graph.shortest_node_path(0, graph.num_nodes - 1)
    assert path[0] == 0 and path[-1] == graph.num_nodes - 1
    edges = {tuple(e) for e in graph.edges.tolist()}
    assert all(tuple(sorted(pair)) in edges for pair in zip(path[:-1], path[1:]))
    length = np.linalg.norm(np.diff(graph.nodes[path], axis=0), axis=1).sum()
    best = dijkstra(graph.adjacency(), indices=0)[graph.num_nodes - 1]
    assert length == pytest.approx(best)


def test_tied_components_are_joined(room_with_wall):
    # Two single-node components of equal size: the join must not pick the same component.
    nav = NavMesh.from_scene(room_with_wall)
    points, _, edges = _join_components(nav, np.array([[2.0, 1.0], [4.0, 1.0]]), ["free", "free"],
                                        np.zeros((0, 2), np.int64))
    n = len(points)
    assert np.all(edges[:, 0] != edges[:, 1])
    adj = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    assert connected_components(adj, directed=False)[0] == 1
    assert all(nav.segment_navigable(points[a], points[b]) for a, b in edges)


def line_graph() -> NavGraph:
    """Nodes 0 - 1 - 2 along y = 0, 1 m apart, and node 3 on its own."""
    nodes = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [0.0, 3.0]])
    return NavGraph("hand", nodes, np.array([[0, 1], [1, 2]], np.int64), ("free",) * 4)


def test_neighbours_nearest_node_and_node_paths_on_a_hand_graph():
    from dgnav.errors import SceneError

    graph = line_graph()
    assert sorted(graph.neighbours(1).tolist()) == [0, 2]
    assert graph.neighbours(0).tolist() == [1] and graph.neighbours(3).tolist() == []
    assert graph.nearest_node((1.9, 0.2)) == 2 and graph.nearest_node((0.1, 2.0)) == 3
    assert graph.shortest_node_path(0, 2) == [0, 1, 2]
    assert graph.shortest_node_path(2, 2) == [2]  # a node to itself: the one-node path
    with pytest.raises(SceneError, match="no path"):
        graph.shortest_node_path(0, 3)


def test_navgraph_config_bounds():
    from dgnav.errors import ConfigError
    from dgnav.sim.navgraph import NavGraphConfig

    assert NavGraphConfig(follow_margin_m=0.0).follow_margin_m == 0.0  # no extra clearance is allowed
    with pytest.raises(ConfigError, match="follow_margin_m"):
        NavGraphConfig(follow_margin_m=-0.1)
    with pytest.raises(ConfigError, match="max_edge_m"):
        NavGraphConfig(min_spacing_m=1.2, max_edge_m=1.2)  # must exceed, not equal


def test_free_nodes_keep_only_the_door_spacing_from_a_door_node(empty_room):
    """Poisson filling keeps free nodes door_spacing_m (0.6 m) from door nodes and min_spacing_m
    (1.2 m) from the others: around a door node in the middle of the room a free node comes closer
    than 1.2 m, around a junction node there none does."""
    from dgnav.sim.navgraph import NavGraphConfig, _poisson_fill

    nav = NavMesh.from_scene(empty_room).with_margin(0.1)
    centre = np.array([3.0, 2.0])
    for kind, lo, hi in (("door", 0.6, 1.2), ("junction", 1.2, np.inf)):
        out = _poisson_fill(nav, [centre], np.random.default_rng(0), NavGraphConfig(), [kind])
        d = np.linalg.norm(np.array([p for p, k in out if k == "free"]) - centre, axis=1)
        assert lo - 1e-9 <= d.min() < hi, kind
