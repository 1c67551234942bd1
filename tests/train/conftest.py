import pytest
import torch

from dgnav.checkpoint import save_checkpoint
from dgnav.mapping.waypoints import WaypointPredictor, WaypointPredictorConfig
from dgnav.model.view_encoder import ViewEncoder, ViewEncoderConfig


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    torch.manual_seed(0)
    d = tmp_path_factory.mktemp("models")
    wp_cfg = WaypointPredictorConfig(hidden=16, heads=2, layers=1)
    save_checkpoint(d / "wp.pt", {"kind": "waypoint_predictor", "model": WaypointPredictor(wp_cfg).state_dict(),
                                  "model_config": wp_cfg.to_dict(), "step": 0})
    ve_cfg = ViewEncoderConfig(channels=(4,), feature_dim=8)
    save_checkpoint(d / "ve.pt", {"kind": "view_encoder", "model": ViewEncoder(ve_cfg).state_dict(),
                                  "model_config": ve_cfg.to_dict(), "step": 0})
    return d / "wp.pt", d / "ve.pt"
