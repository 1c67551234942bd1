import numpy as np
import pytest
import torch

from dgnav.model.batch import StepRecord, collate, token_to_action
from dgnav.model.policy import NODE_GHOST, NODE_PAD, NODE_STOP, NODE_VISITED


def record(p, ghosts, label):
    n = 1 + p + len(ghosts)
    pos = np.arange(n * 7, dtype=np.float32).reshape(n, 7)
    dist = np.arange(n * n, dtype=np.float32).reshape(n, n)
    return StepRecord(p, ghosts, [[0], [1, 13]][:len(ghosts)], pos, dist, label)


def test_collate_pads_into_the_shared_layout():
    a = record(1, [5], label=2)  # STOP, v0, g5: label = g5
    b = record(2, [3, 7], label=0)  # STOP, v0, v1, g3, g7: label = STOP
    views = [np.ones((1, 12, 4)), np.full((2, 12, 4), 2.0)]
    words = [np.ones((3, 6)), np.ones((5, 6))]
    x, labels = collate([a, b], views, words)
    # padded layout: STOP, 2 visited slots, 2 ghost slots
    assert x.node_type.tolist() == [[NODE_STOP, NODE_VISITED, NODE_PAD, NODE_GHOST, NODE_PAD],
                                    [NODE_STOP, NODE_VISITED, NODE_VISITED, NODE_GHOST, NODE_GHOST]]
    assert labels.tolist() == [3, 0]
    assert x.word_valid.sum(1).tolist() == [3, 5] and x.views.shape == (3, 12, 4)  # 1 + 2 panoramas
    assert x.visited_index.tolist() == [[0, 0], [1, 2]] and x.step_group.tolist() == [0, 1]
    assert torch.equal(x.pos_features[0, 3], torch.from_numpy(a.pos_features[2]))  # ghost moved to slot 3
    assert x.dist_m[0, 1, 3] == a.dist_m[1, 2] and x.dist_m[0, 2].abs().sum() == 0  # padded row empty
    assert x.ghost_source_valid[1].tolist() == [[True, False], [True, True]]
    assert x.ghost_sources[1, 1].tolist() == [12 + 1, 12 + 13]  # record b's panoramas start at index 1
    assert token_to_action(a, 3, 2) == 5 and token_to_action(a, 0, 2) is None
    with pytest.raises(ValueError):
        token_to_action(a, 1, 2)
