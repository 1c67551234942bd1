import math

import numpy as np
import pytest
import torch

from dgnav.errors import ConfigError, DgnavError
from dgnav.mapping.heatmap import HeatmapConfig, render_heatmap
from dgnav.mapping.waypoint_data import heatmap_metrics, pool_depth
from dgnav.mapping.waypoints import WaypointPredictor, WaypointPredictorConfig

SMALL = WaypointPredictorConfig(hidden=32, heads=2, input_px=16, dropout=0.0)


def test_output_shape_and_pooling_of_larger_inputs():
    torch.manual_seed(0)
    model = WaypointPredictor(SMALL).eval()
    d = torch.rand(3, 12, 32, 32) * 5
    heat = model(d)
    assert heat.shape == (3, 120, 12)
    # a 32 px input is area-pooled to 16 px: the same as pooling first
    pooled = torch.from_numpy(pool_depth(d.numpy(), 16))
    assert torch.allclose(heat, model(pooled), atol=1e-5)


def test_rotating_the_panorama_by_one_view_rotates_the_heatmap_by_ten_bins():
    # new view k = old view k+1 means the agent turned 30 deg left: every waypoint's relative
    # angle drops by 30 deg (10 bins), so new heat[a] = old heat[a + 10].
    torch.manual_seed(1)
    model = WaypointPredictor(SMALL).eval()
    d = torch.rand(2, 12, 16, 16) * 5
    old = model(d)
    new = model(torch.roll(d, -1, dims=1))
    assert torch.allclose(new, torch.roll(old, -10, dims=1), atol=1e-5)


def test_view_k_covers_its_own_sector():
    # Zero all weights, then make view 0's head emit a bump at its 5th sub-bin (the centre):
    # after the roll that lands on angle bin 0 (straight ahead).
    model = WaypointPredictor(SMALL).eval()
    with torch.no_grad():
        for p in model.parameters():
            p.zero_()
        bias = torch.zeros(10, 12)
        bias[5, 3] = 1.0
        model.head.bias.copy_(bias.reshape(-1))
    heat = model(torch.rand(1, 12, 16, 16))[0]
    hits = torch.nonzero(heat == 1.0).tolist()
    assert [0, 3] in hits and [10, 3] in hits and len(hits) == 12  # one per view, view k at bin 10 k


def test_candidates_at_most_five_and_need_depth():
    model = WaypointPredictor(SMALL)
    with torch.no_grad():
        model.head.bias.fill_(9.0)  # everything above threshold: NMS still keeps 5
    angles, dists = model.candidates(observation={"depth": np.ones((12, 16, 16), np.float32)})
    assert len(angles) == len(dists) == 5
    assert np.all(np.abs(angles) <= math.pi) and np.all((dists >= 0.25) & (dists <= 3.0))
    with pytest.raises(DgnavError, match="depth"):
        model.candidates((0, 0), 0.0, observation=None)


def test_config_validation():
    with pytest.raises(ConfigError, match="heads"):
        WaypointPredictorConfig(hidden=30, heads=4)
    with pytest.raises(ConfigError, match="input_px"):
        WaypointPredictorConfig(input_px=12)
    assert WaypointPredictorConfig.from_dict(SMALL.to_dict()) == SMALL


def test_pool_depth_is_an_area_mean():
    d = np.arange(16, dtype=float).reshape(1, 4, 4)
    assert np.allclose(pool_depth(d, 2), [[[2.5, 4.5], [10.5, 12.5]]])
    with pytest.raises(ConfigError):
        pool_depth(d, 3)


def test_heatmap_metrics_on_ground_truth_heatmaps():
    c = HeatmapConfig()
    targets = np.full((2, 24, 2), np.nan)
    targets[0, :3] = [[0, 3], [40, 7], [80, 1]]  # three well separated waypoints
    targets[1, :2] = [[10, 4], [70, 10]]
    heats = np.stack([render_heatmap(t[np.isfinite(t[:, 0])], None, c) for t in targets])
    m = heatmap_metrics(heats, targets, c, threshold=5.0)
    assert m["matched_frac"] == 1.0 and m["precision"] == 1.0 and m["error_m"] < 1e-6
    assert m["candidates"] == 2.5 and m["true_waypoints"] == 2.5
    empty = heatmap_metrics(np.zeros_like(heats), targets, c)
    assert empty["matched_frac"] == 0.0 and empty["candidates"] == 0.0 and math.isnan(empty["error_m"])


def test_depth_beyond_max_depth_reads_as_max_depth():
    """Depth is clipped to max_depth_m (10 m) before scaling: 15 m and 20 m look like 10 m."""
    torch.manual_seed(2)
    model = WaypointPredictor(SMALL).eval()
    at = {m: model(torch.full((1, 12, 16, 16), m)) for m in (10.0, 15.0, 20.0, 5.0)}
    assert torch.equal(at[15.0], at[10.0]) and torch.equal(at[20.0], at[10.0])
    assert not torch.equal(at[5.0], at[10.0])


def test_predict_heatmap_leaves_the_training_mode_as_it_was():
    model = WaypointPredictor(SMALL)
    depth = np.ones((12, 16, 16), np.float32)
    model.train()
    assert model.predict_heatmap(depth).shape == (120, 12) and model.training
    model.eval()
    model.predict_heatmap(depth)
    assert not model.training


def test_negative_layers_are_refused():
    with pytest.raises(ConfigError, match="layers"):
        WaypointPredictorConfig(layers=-1)
