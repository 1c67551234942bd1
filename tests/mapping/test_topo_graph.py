import json

import numpy as np
import pytest

from dgnav.errors import DgnavError
from dgnav.mapping.topo_graph import TopoGraph


def start_graph():
    g = TopoGraph()
    g.add_visited((0.0, 0.0))
    return g


def test_create_merge_localize():
    g = start_graph()
    s = g.update(0, [(2.0, 0.0), (0.0, 2.0)], gamma_m=0.5, features=[[1.0], [3.0]])
    assert (s.created, s.merged, s.localized) == (2, 0, 0) and g.num_ghosts == 2
    # Within gamma of ghost 0 -> merged; its mean moves and its feature averages.
    s = g.update(0, [(2.4, 0.0)], gamma_m=0.5, features=[[5.0]])
    assert s.merged == 1 and g.num_ghosts == 2
    ghost = g.ghosts[0]
    assert np.allclose(ghost.position, [2.2, 0.0]) and np.allclose(ghost.feature, [3.0])
    # Within gamma of the visited node -> localized, nothing new.
    s = g.update(0, [(0.3, 0.0)], gamma_m=0.5)
    assert s.localized == 1 and g.num_nodes == 3
    # A smaller gamma makes a new ghost instead of merging.
    s = g.update(0, [(2.6, 0.0)], gamma_m=0.25)
    assert s.created == 1 and g.num_ghosts == 3


def test_visited_nodes_win_over_ghosts_and_fronts_accumulate():
    g = start_graph()
    g.update(0, [(1.0, 0.0)], 0.5)
    n1 = g.consume_ghost(0, (1.0, 0.0), came_from=0)
    assert g.num_ghosts == 0 and g.num_visited == 2 and (0, 1) in g.edges
    g.update(n1, [(2.0, 0.0)], 0.5)
    n2 = g.add_visited((1.0, 1.0), link_to=n1)
    g.update(n2, [(2.1, 0.2), (0.1, 0.1)], 0.5)  # merges into ghost 1, localizes to node 0
    assert g.ghosts[1].fronts == [n1, n2]
    assert (0, n2) in g.edges


def test_distance_matrix_by_hand():
    # Visited 0 (0,0) - 1 (2,0) - 2 (2,2); ghost A at (4,0) seen from 1; ghost B at (2,4) from 2.
    g = TopoGraph()
    g.add_visited((0, 0))
    g.add_visited((2, 0), link_to=0)
    g.add_visited((2, 2), link_to=1)
    g.update(1, [(4, 0)], 0.5)
    g.update(2, [(2, 4)], 0.5)
    d = g.distance_matrix()
    assert d.shape == (5, 5)
    expected = np.array([
        [0, 2, 4, 4, 6],   # node 0: to A via 1 (2 + 2), to B via 2 (4 + 2)
        [2, 0, 2, 2, 4],
        [4, 2, 0, 4, 2],
        [4, 2, 4, 0, 6],   # A - B: |A-1| + path(1, 2) + |2-B| = 2 + 2 + 2
        [6, 4, 2, 6, 0],
    ], float)
    assert np.allclose(d, expected)
    assert np.allclose(d, d.T)
    assert g.shortest_node_path(0, 2) == [0, 1, 2]


def test_distance_matrix_takes_the_nearest_of_several_fronts():
    # Visited 0 (0,0) - 1 (2,0); ghost A at (1,1) seen from both; ghost B at (3,0) seen from 1 only.
    g = TopoGraph()
    g.add_visited((0, 0))
    g.add_visited((2, 0), link_to=0)
    g.update(0, [(1, 1)], 0.5)
    g.update(1, [(1, 1), (3, 0)], 0.5)
    assert g.ghosts[0].fronts == [0, 1] and g.ghosts[1].fronts == [1]
    r = np.sqrt(2.0)
    expected = np.array([
        [0, 2, r, 3],
        [2, 0, r, 1],
        [r, r, 0, r + 1],  # A - B through front 1 of both: |A-1| + 0 + |1-B|
        [3, 1, r + 1, 0],
    ])
    assert np.allclose(g.distance_matrix(), expected)


def test_kept_distances_and_ghost_means_follow_the_graph():
    """visited_distances and Ghost.position are kept between calls: a new edge, node or merged
    candidate must show, and changing a returned array must not change the graph's."""
    g = TopoGraph()
    g.add_visited((0, 0))
    g.add_visited((2, 0), link_to=0)
    g.add_visited((2, 2), link_to=1)
    assert g.visited_distances()[0, 2] == 4.0
    g.visited_distances()[0, 2] = -1.0  # a caller's scribble
    assert g.visited_distances()[0, 2] == 4.0
    g._link(0, 2)  # a shortcut: the diagonal
    assert g.visited_distances()[0, 2] == pytest.approx(2 * np.sqrt(2))
    g.add_visited((0, 2), link_to=2)
    assert g.visited_distances().shape == (4, 4) and g.visited_distances()[3, 1] == pytest.approx(4.0)
    g.update(0, [(-2.0, 0.0)], 0.5)
    ghost = g.ghosts[0]
    assert np.array_equal(ghost.position, [-2.0, 0.0])
    ghost.position[0] = 99.0
    g.update(0, [(-2.4, 0.0)], 0.5)  # merged: the mean moves
    assert np.allclose(ghost.position, [-2.2, 0.0]) and np.allclose(g.ghost_positions(), [[-2.2, 0.0]])


def test_snapshot_is_json_and_errors():
    g = start_graph()
    g.update(0, [(1.0, 1.0)], 0.5)
    g.set_stop_prob(0, 0.3)
    snap = json.loads(json.dumps(g.snapshot()))
    assert snap["visited"] == [[0.0, 0.0]] and snap["ghosts"][0]["fronts"] == [0]
    assert snap["stop_probs"] == [0.3]
    with pytest.raises(DgnavError, match="no visited node"):
        g.update(5, [(0, 0)], 0.5)
    with pytest.raises(DgnavError, match="no ghost"):
        g.consume_ghost(42, (0, 0), 0)
    with pytest.raises(DgnavError, match="gamma"):
        g.update(0, [(3, 3)], 0.0)


def test_smaller_gamma_gives_more_nodes():
    rng = np.random.default_rng(0)
    counts = []
    for gamma in (0.25, 0.4, 0.5):
        g = start_graph()
        node = 0
        for step in range(10):
            here = np.array([step * 1.0, 0.0])
            cands = here + rng.normal(scale=0.6, size=(5, 2)) + [1.0, 0.0]
            g.update(node, cands, gamma)
            node = g.add_visited(here + [1.0, 0.0], link_to=node)
        counts.append(g.num_nodes)
        rng = np.random.default_rng(0)
    assert counts[0] > counts[1] > counts[2]


def test_ghosts_keep_the_sources_of_their_candidates():
    g = TopoGraph()
    g.add_visited((0.0, 0.0))
    g.update(0, [(2.0, 0.0), (0.0, 2.0)], gamma_m=0.5, sources=[(0, 0), (0, 3)])
    g.add_visited((1.0, 0.0), link_to=0)
    g.update(1, [(2.2, 0.1)], gamma_m=0.5, sources=[(1, 0)])
    assert g.ghosts[0].sources == [(0, 0), (1, 0)] and g.ghosts[1].sources == [(0, 3)]


def test_shortest_paths_equal_scipys_undirected_search():
    """The kept Dijkstra searches the two-way matrix as a directed graph: the distances and the
    predecessors (the routes the controller walks) are scipy's undirected ones, bit for bit."""
    from scipy.sparse.csgraph import dijkstra

    rng = np.random.default_rng(3)
    for trial in range(30):
        g = TopoGraph()
        for k in range(int(rng.integers(2, 25))):
            link = int(rng.integers(k)) if k else None
            g.add_visited(rng.uniform(-8, 8, 2), link_to=link)
        for _ in range(int(rng.integers(0, 10))):  # loops: more than one route between nodes
            a, b = (int(v) for v in rng.choice(g.num_visited, 2, replace=False))
            g._link(a, b)
        dist, pred = g._shortest_paths()
        ref_dist, ref_pred = dijkstra(g._visited_graph(), directed=False, return_predecessors=True)
        assert np.array_equal(dist, ref_dist) and np.array_equal(pred, ref_pred), trial


def test_candidate_exactly_gamma_from_a_visited_node_is_localized():
    # |(0.5, 0) - (0, 0)| = 0.5 = gamma exactly: rule 1 says <= gamma -> localized, no ghost.
    g = start_graph()
    s = g.update(0, [(0.5, 0.0)], gamma_m=0.5)
    assert (s.localized, s.merged, s.created) == (1, 0, 0) and g.num_ghosts == 0


def test_candidate_exactly_gamma_from_a_ghost_mean_is_merged():
    # Ghost at (2, 0); a candidate at (2.5, 0) is exactly 0.5 from its mean (2.5 from the node).
    g = start_graph()
    g.update(0, [(2.0, 0.0)], gamma_m=0.5)
    s = g.update(0, [(2.5, 0.0)], gamma_m=0.5)
    assert (s.merged, s.created) == (1, 0) and g.num_ghosts == 1
    assert np.allclose(g.ghosts[0].position, [2.25, 0.0])


def test_a_merge_moves_the_ghost_mean_for_later_candidates_of_the_same_update():
    # Ghost at (2, 0). One update with (2.4, 0) then (1.55, 0): the first merge moves the mean to
    # (2.2, 0); the second is 0.65 from it (> 0.5), so it is a new ghost. Against the stale mean
    # (2, 0) it would be 0.45 away and wrongly merge.
    g = start_graph()
    g.update(0, [(2.0, 0.0)], gamma_m=0.5)
    s = g.update(0, [(2.4, 0.0), (1.55, 0.0)], gamma_m=0.5)
    assert (s.merged, s.created) == (1, 1) and g.num_ghosts == 2
    assert np.allclose(g.ghosts[0].position, [2.2, 0.0]) and np.allclose(g.ghosts[1].position, [1.55, 0.0])


def test_update_from_the_next_unbuilt_node_id_is_refused_and_adds_nothing():
    # One visited node (id 0): id 1 does not exist yet, and no ghost may get it as a front.
    g = start_graph()
    with pytest.raises(DgnavError, match="no visited node 1"):
        g.update(1, [(5.0, 5.0)], gamma_m=0.5)
    assert g.num_ghosts == 0
