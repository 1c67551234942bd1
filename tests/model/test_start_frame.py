import math

import numpy as np
import pytest
import torch

from dgnav.agent.graph_inputs import start_pose_in_agent_frame
from dgnav.model.batch import StepRecord, collate, mirror_record
from dgnav.model.start_frame import start_frame_features


def test_a_token_is_placed_as_seen_from_the_start():
    """Start at the origin facing +x; the agent now at (2, 0) facing +y; a ghost at (2, 3), 3 m ahead."""
    start = start_pose_in_agent_frame((2.0, 0.0), math.pi / 2, (0.0, 0.0), 0.0)
    assert start == pytest.approx((0.0, 2.0, -math.pi / 2))  # the start lies 2 m to the agent's left
    pos = torch.zeros(1, 3, 7)  # STOP, the ghost, padding
    pos[0, 1, 1], pos[0, 1, 4] = 1.0, 3.0 / 30  # bearing 0, 3 m
    dist = torch.zeros(1, 3, 3)
    dist[0, 1, 2] = 7.0  # path distance from token 1 (the start node) to token 2
    f = start_frame_features(pos, dist, torch.tensor([start]))[0]
    b = math.atan2(3.0, 2.0)  # the ghost at (2, 3) in the start's frame (here the world frame)
    assert f[1].tolist() == pytest.approx([math.sin(b), math.cos(b), math.hypot(2, 3) / 30, 0.0], abs=1e-5)
    assert f[0].tolist() == pytest.approx([0.0, 1.0, 2 / 30, 0.0], abs=1e-5)  # STOP: the agent, 2 m ahead of the start
    assert float(f[2, 3]) == pytest.approx(7 / 30)


def test_at_the_start_the_frame_is_the_agents_own():
    pos = torch.zeros(1, 2, 7)
    pos[0, 1, 0], pos[0, 1, 1], pos[0, 1, 4] = math.sin(0.7), math.cos(0.7), 4.0 / 30
    f = start_frame_features(pos, torch.zeros(1, 2, 2), torch.zeros(1, 3))[0]
    assert f[1, :3].tolist() == pytest.approx(pos[0, 1, [0, 1, 4]].tolist(), abs=1e-5)


def record(start_pose=None):
    return StepRecord(1, [0], [[0]], np.zeros((3, 7), np.float32), np.zeros((3, 3), np.float32), 2,
                      start_pose=start_pose)


def test_start_poses_are_batched_reflected_and_saved():
    views, words = [np.zeros((1, 12, 8), np.float32)] * 2, [np.zeros((2, 4), np.float32)] * 2
    inputs, _ = collate([record((1.0, 2.0, 0.5)), record((0.0, -1.0, 0.0))], views, words)
    assert inputs.start_pose.tolist() == [[1.0, 2.0, 0.5], [0.0, -1.0, 0.0]]
    assert collate([record((1.0, 2.0, 0.5)), record()], views, words)[0].start_pose is None  # one is unknown
    assert mirror_record(record((1.0, 2.0, 0.5))).start_pose == (1.0, -2.0, -0.5)
    assert StepRecord(**record((1.0, 2.0, 0.5)).to_dict()).start_pose == (1.0, 2.0, 0.5)
    assert "start_pose" not in record().to_dict()
