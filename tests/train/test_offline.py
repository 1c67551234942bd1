import pytest
import torch

from dgnav.errors import ConfigError, DatasetError
from dgnav.mapping.waypoints import WaypointPredictor, WaypointPredictorConfig
from dgnav.model.view_encoder import ViewEncoder, ViewEncoderConfig
from dgnav.train.checkpoint import save_checkpoint
from dgnav.train.offline import CollectConfig, collect_rollouts, load_rollouts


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


def test_collection_is_sharded_resumable_and_labelled(smoke_benchmark, models, tmp_path):
    root = smoke_benchmark[0]
    cfg = CollectConfig(split="val_unseen", max_episodes=3, shard_size=2, rollouts_per_episode=2,
                        max_planning_steps=3, teacher="ndtw")
    paths = collect_rollouts(root, tmp_path, *models, cfg, progress=False)
    assert [p.name for p in paths] == ["shard_00000.pt", "shard_00001.pt"]
    before = paths[0].stat().st_mtime_ns
    paths[1].unlink()  # as if killed before the last shard
    again = collect_rollouts(root, tmp_path, *models, cfg, progress=False)
    assert again == paths and paths[1].exists() and paths[0].stat().st_mtime_ns == before
    rollouts = load_rollouts(paths)
    assert len(rollouts) == 6 and [r["rollout"] for r in rollouts[:2]] == [0, 1]
    for r in rollouts:
        assert r["views"].shape[1:] == (12, 8) and len(r["views"]) >= len(r["records"])
        assert len(r["records"]) >= 1 and all(rec.label >= 0 for rec in r["records"])
        assert r["records"][0].num_visited == 1
    with pytest.raises(ConfigError, match="another config"):
        collect_rollouts(root, tmp_path, *models, CollectConfig(split="val_unseen", max_episodes=3), progress=False)
    paths[1].unlink()
    with pytest.raises(DatasetError, match="missing rollout shard"):
        load_rollouts(paths)
