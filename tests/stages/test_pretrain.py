"""Pretraining stages: the poses they ask for, the config they train with, what they report (the
sample generators and trainers stood in for)."""

import json

import pytest

from dgnav.stages import pretrain_view_encoder, pretrain_waypoints


@pytest.fixture
def run_folder(tmp_path, monkeypatch):
    """A smoke run folder with a benchmark manifest, as the working directory."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "runs" / "smoke" / "benchmark").mkdir(parents=True)
    (tmp_path / "runs" / "smoke" / "benchmark" / "manifest.json").write_text("{}")
    return tmp_path / "runs" / "smoke"


def test_pretrain_waypoints_asks_for_a_quarter_as_many_val_poses_but_at_least_8(run_folder, monkeypatch):
    """``poses`` P: P per train house and max(P // 4, 8) per val_unseen house; none: the profile's
    (smoke: 16, 8). The report keeps the last epoch's val_ metrics without their prefix."""
    import dgnav.mapping.waypoint_data as waypoint_data
    import dgnav.train.waypoints as waypoints

    asked, trained = [], []
    monkeypatch.setattr(waypoint_data, "generate_pairs", lambda bench, split, out, cfg, workers, progress: (
        asked.append((split, cfg.poses_per_scene, cfg.seed)), f"pairs {split}")[1])

    def train(train, val, out, config, progress, device, precision):
        trained.append((train, val, config.epochs, config.seed))
        return {"epochs": [{"loss": 2.0, "val_matched_frac_top5": 0.1},
                           {"loss": 1.0, "val_matched_frac_top5": 0.6, "val_error_m": 0.3}]}

    monkeypatch.setattr(waypoints, "train_waypoint_predictor", train)
    monkeypatch.setattr(waypoints, "oracle_metrics", lambda pairs: {"matched_frac_top5": 0.9})
    result = pretrain_waypoints("smoke", seed=2, poses=12, epochs=5, device="cpu", progress=False)
    assert asked == [("train", 12, 2), ("val_unseen", 8, 2)]
    assert trained == [("pairs train", "pairs val_unseen", 5, 2)]
    assert result["learned"] == {"matched_frac_top5": 0.6, "error_m": 0.3}
    assert result["oracle"] == {"matched_frac_top5": 0.9} and result["seed"] == 2
    assert json.loads((run_folder / "waypoints" / "metrics.json").read_text()) == result
    asked.clear()
    pretrain_waypoints("smoke", poses=40, device="cpu", progress=False)
    assert [n for _, n, _ in asked] == [40, 10]
    asked.clear()
    pretrain_waypoints("smoke", device="cpu", progress=False)
    assert [n for _, n, _ in asked] == [16, 8] and trained[-1][2] == 2  # smoke's poses and epochs


def test_pretrain_view_encoder_asks_for_a_quarter_as_many_val_poses_but_at_least_2(run_folder, monkeypatch):
    import dgnav.data.view_labels as view_labels
    import dgnav.train.view_encoder as view_encoder

    asked = []
    monkeypatch.setattr(view_labels, "generate_views", lambda bench, split, out, cfg, workers, progress: (
        asked.append((split, cfg.poses_per_scene)), f"views {split}")[1])
    monkeypatch.setattr(view_encoder, "train_view_encoder", lambda train, val, out, config, progress, device,
                        precision: {"epochs": [{"loss": 1.0, "val_room_acc": 0.7}]})
    result = pretrain_view_encoder("smoke", poses=4, device="cpu", progress=False)
    assert asked == [("train", 4), ("val_unseen", 2)]
    assert result["val_unseen"] == {"room_acc": 0.7}
    assert json.loads((run_folder / "view_encoder" / "metrics.json").read_text()) == result
