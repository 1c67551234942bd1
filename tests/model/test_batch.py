import numpy as np
import pytest
import torch

from dgnav.model.batch import StepRecord, collate, token_to_action
from dgnav.model.planner_inputs import NODE_GHOST, NODE_PAD, NODE_STOP, NODE_VISITED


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


def test_groups_with_one_view_key_share_the_longest_panorama_prefix():
    a, b, c = record(1, [5], label=2), record(2, [3, 7], label=0), record(1, [5], label=0)
    seq = np.arange(3 * 12 * 4, dtype=np.float32).reshape(3, 12, 4)  # one rollout's panoramas
    other = np.full((1, 12, 4), -1.0)
    views = {0: seq[:1], 1: seq[:2], 2: other}
    words = {k: np.ones((2 + k, 6)) for k in range(3)}
    x, _ = collate([a, b, c], views, words, groups=[0, 1, 2], view_keys={0: "r", 1: "r", 2: "o"})
    assert x.views.shape == (3, 12, 4) and torch.equal(x.views[:2], torch.from_numpy(seq[:2]))  # seq[:2] once
    assert x.visited_index.tolist() == [[0, 0], [0, 1], [2, 0]] and x.step_group.tolist() == [0, 1, 2]
    assert x.ghost_sources[1, 1].tolist() == [1, 13] and x.ghost_sources[2, 0].tolist() == [2 * 12, 0]
    assert x.word_valid.sum(1).tolist() == [2, 3, 4]  # each group keeps its own words
    apart, _ = collate([a, b, c], views, words, groups=[0, 1, 2])
    assert apart.views.shape == (4, 12, 4)  # without keys: 1 + 2 + 1 panoramas


def test_a_record_round_trips_through_its_dict_and_old_start_poses_are_ignored():
    rec = StepRecord(1, [4], [[2]], np.ones((3, 7), np.float32), np.eye(3, dtype=np.float32), label=2,
                     position_xy=(1.0, 2.0), heading_rad=0.5)
    back = StepRecord.from_dict(rec.to_dict())
    assert (back.num_visited, back.ghost_ids, back.ghost_sources, back.label) == (1, [4], [[2]], 2)
    assert back.position_xy == (1.0, 2.0) and back.heading_rad == 0.5
    assert np.array_equal(back.pos_features, rec.pos_features) and np.array_equal(back.dist_m, rec.dist_m)
    old = rec.to_dict() | {"start_pose": (0.0, 0.0, 0.0)}  # Stage A shards recorded up to fa00987
    assert StepRecord.from_dict(old).to_dict().keys() == rec.to_dict().keys()


def test_goes_back_means_the_label_is_a_ghost_an_earlier_node_saw_first():
    n = 1 + 3 + 2
    def at(label, sources=([1, 30], [24])):  # ghost 0 first seen from node 0 (view 1), ghost 1 from node 2
        return StepRecord(3, [7, 9], [list(s) for s in sources], np.zeros((n, 7), np.float32),
                          np.zeros((n, n), np.float32), label)
    assert at(4).goes_back  # ghost 0: left at step 0, the agent now stands at node 2
    assert not at(5).goes_back  # ghost 1: seen first from here
    assert not at(0).goes_back and not at(2).goes_back and not at(-1).goes_back  # STOP, a visited node, no label
    assert not at(4, ([30, 25], [24])).goes_back  # both seen first from node 2
