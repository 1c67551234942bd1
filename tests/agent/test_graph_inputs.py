import math

import numpy as np

from dgnav.agent.graph_inputs import label_of, step_record
from dgnav.agent.map_agent import candidate_view
from dgnav.mapping.topo_graph import TopoGraph


def test_step_record_of_a_hand_built_map():
    g = TopoGraph()
    g.add_visited((0.0, 0.0))
    g.add_visited((3.0, 0.0), link_to=0)
    g.update(1, [(3.0, 4.0)], gamma_m=0.5, sources=[(1, 3)])  # ghost 0, straight left of node 1 at heading 0
    rec = step_record(g, 1, (3.0, 0.0), 0.0)
    assert rec.num_visited == 2 and rec.ghost_ids == [0] and rec.ghost_sources == [[1 * 12 + 3]]
    assert rec.pos_features.shape == (4, 7) and np.all(rec.pos_features[0] == 0)  # STOP
    # ghost token (index 3): bearing +90 deg, Euclidean 4 m, path 4 m from node 1, step 0
    assert np.allclose(rec.pos_features[3], [1, 0, 0, 1, 4 / 30, 4 / 30, 0], atol=1e-6)
    # visited node 0: behind the agent, 3 m away, step 0; node 1: here, step 1
    assert np.allclose(rec.pos_features[1], [0, -1, 0, 1, 0.1, 0.1, 0.0], atol=1e-6)
    assert np.allclose(rec.pos_features[2, 4:], [0, 0, 0.1])
    assert rec.dist_m[1, 3] == 7.0 and rec.dist_m[0].sum() == 0  # node 0 -> node 1 -> ghost
    assert label_of(rec, 0) == 3 and label_of(rec, None) == 0


def test_candidate_view_sectors():
    assert candidate_view(0.0) == 0 and candidate_view(math.radians(14)) == 0
    assert candidate_view(math.radians(16)) == 1 and candidate_view(math.pi / 2) == 3
    assert candidate_view(-math.pi / 2) == 9 and candidate_view(math.pi) == 6
