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
