"""Pretraining stages: the waypoint predictor and the view encoder, each on samples it generates."""

from __future__ import annotations

from dgnav.io import json_safe, write_json
from dgnav.train.pipeline import RunPaths

# poses per scene (train, val_unseen); quick: 36 train houses x 70 (~2.5k pairs, as many as the
# 12 x 200 it had before it had more houses), 16 val_unseen houses x 13 (about the 4 x 50 of
# benchmark version 1: validation only reports, it selects nothing)
WAYPOINT_POSES = {"smoke": (16, 8), "quick": (70, 13), "full": (300, 75)}
VIEW_POSES = {"smoke": (4, 2), "quick": (14, 3), "full": (60, 15)}  # panoramas of 12 views


def pretrain_waypoints(profile: str, seed: int = 0, poses: int | None = None, epochs: int | None = None,
                       workers: int = 2, progress: bool = True) -> dict:
    from dgnav.mapping.waypoint_data import WaypointDataConfig, generate_pairs
    from dgnav.train.waypoints import WaypointTrainConfig, oracle_metrics, train_waypoint_predictor

    paths = RunPaths(profile)
    out = paths.base / "waypoints"
    n = dict(zip(("train", "val_unseen"), (poses, max(poses // 4, 8)) if poses else WAYPOINT_POSES[profile]))
    pairs = {split: generate_pairs(paths.benchmark, split, out / f"pairs_{split}.npz",
                                   WaypointDataConfig(poses_per_scene=n[split], seed=seed), workers=workers,
                                   progress=progress)
             for split in n}
    config = WaypointTrainConfig.for_profile(profile, seed=seed, **({"epochs": epochs} if epochs else {}))
    history = train_waypoint_predictor(pairs["train"], pairs["val_unseen"], out, config, progress=progress)
    result = {"learned": {k[4:]: v for k, v in history["epochs"][-1].items() if k.startswith("val_")},
              "oracle": oracle_metrics(pairs["val_unseen"]), "seed": seed, "history": history["epochs"]}
    write_json(out / "metrics.json", json_safe(result))
    return result


def pretrain_view_encoder(profile: str, seed: int = 0, poses: int | None = None, epochs: int | None = None,
                          workers: int = 2, progress: bool = True) -> dict:
    from dgnav.data.view_labels import ViewDataConfig, generate_views
    from dgnav.train.view_encoder import ViewTrainConfig, train_view_encoder

    paths = RunPaths(profile)
    out = paths.base / "view_encoder"
    n = dict(zip(("train", "val_unseen"), (poses, max(poses // 4, 2)) if poses else VIEW_POSES[profile]))
    views = {split: generate_views(paths.benchmark, split, out / f"views_{split}.npz",
                                   ViewDataConfig(poses_per_scene=n[split], seed=seed), workers=workers,
                                   progress=progress)
             for split in n}
    config = ViewTrainConfig.for_profile(profile, seed=seed, **({"epochs": epochs} if epochs else {}))
    history = train_view_encoder(views["train"], views["val_unseen"], out, config, progress=progress)
    result = {"val_unseen": {k[4:]: v for k, v in history["epochs"][-1].items() if k.startswith("val_")},
              "seed": seed, "history": history["epochs"]}
    write_json(out / "metrics.json", json_safe(result))
    return result
