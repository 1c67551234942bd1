import numpy as np
import pytest
import torch

from dgnav.model.batch import StepRecord, collate, mirror_record, mirror_views, token_to_action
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


def test_mirror_views_reflects_each_panorama_about_its_heading():
    views = np.arange(2 * 12, dtype=np.float32).reshape(2, 12, 1)  # view k holds k (+ 12 per panorama)
    out = mirror_views(views)
    assert out[0, :, 0].tolist() == [0, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1]  # view k <- view -k
    assert out[1, 3, 0] == 12 + 9 and np.array_equal(mirror_views(out), views)


def test_a_mirrored_record_negates_bearings_and_points_at_the_mirrored_views():
    bearings = np.radians([0.0, 60.0, -90.0])  # STOP row, then two ghosts (no visited node)
    pos = np.zeros((3, 7), np.float32)
    pos[:, 0], pos[:, 1] = np.sin(bearings), np.cos(bearings)
    pos[:, 4] = [0.0, 0.1, 0.2]
    # each ghost comes from the view of its bearing on panorama 0 (view k looks at heading + 30k deg)
    rec = StepRecord(1, [4, 7], [[2], [9, 12 + 9]], pos[[0, 0, 1, 2]], np.eye(4, dtype=np.float32), label=3)
    m = mirror_record(rec)
    assert np.allclose(m.pos_features[:, 0], -rec.pos_features[:, 0])
    assert np.array_equal(m.pos_features[:, 1:], rec.pos_features[:, 1:])  # cos, elevation, distances, step
    assert m.ghost_sources == [[10], [3, 12 + 3]]  # +60 deg -> view 10 (-60 deg); -90 deg -> view 3 (+90 deg)
    mirrored_bearing = np.degrees(np.arctan2(m.pos_features[2, 0], m.pos_features[2, 1]))
    assert round(mirrored_bearing / 30) % 12 == m.ghost_sources[0][0]  # still the view it is seen in
    assert (m.label, m.ghost_ids, m.num_visited) == (3, [4, 7], 1) and m.dist_m is rec.dist_m
    assert rec.ghost_sources == [[2], [9, 12 + 9]] and rec.pos_features[2, 0] > 0  # the original is untouched
    assert mirror_record(m).ghost_sources == rec.ghost_sources


def test_goes_back_means_the_label_is_a_ghost_an_earlier_node_saw_first():
    n = 1 + 3 + 2
    def at(label, sources=([1, 30], [24])):  # ghost 0 first seen from node 0 (view 1), ghost 1 from node 2
        return StepRecord(3, [7, 9], [list(s) for s in sources], np.zeros((n, 7), np.float32),
                          np.zeros((n, n), np.float32), label)
    assert at(4).goes_back  # ghost 0: left at step 0, the agent now stands at node 2
    assert not at(5).goes_back  # ghost 1: seen first from here
    assert not at(0).goes_back and not at(2).goes_back and not at(-1).goes_back  # STOP, a visited node, no label
    assert not at(4, ([30, 25], [24])).goes_back  # both seen first from node 2
