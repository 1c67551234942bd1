import numpy as np
import pytest
from scipy.spatial import cKDTree

from dgnav.sim.floorplan import generate_house
from dgnav.sim.navgraph import NavGraph, build_navgraph
from dgnav.sim.navmesh import NavMesh


@pytest.fixture(scope="module")
def house_graph():
    spec = generate_house(3)
    nav = NavMesh.from_scene(spec)
    return spec, nav, build_navgraph(spec, nav)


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
