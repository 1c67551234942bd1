"""Pretraining stages: the waypoint predictor and the view encoder, each on samples it generates.

Each trains on ``device`` (a :mod:`dgnav.devices` setting, default ``auto``; ``precision`` "bf16"
autocasts on CUDA); its samples are rendered by CPU worker processes. Under ``torchrun`` rank 0
renders the samples while the others wait, every rank trains its share of each batch
(:mod:`dgnav.train.distributed`), and rank 0 writes the checkpoints and metrics."""

from __future__ import annotations

from dgnav.devices import check_precision, resolve_device
from dgnav.io import json_safe, write_json
from dgnav.profiles import get_profile
from dgnav.run_paths import RunPaths
from dgnav.train import distributed


def _devices(device, precision: str):
    """(the resolved device, the checked precision), after joining torchrun's group if there is one."""
    device = resolve_device(device, "device")
    precision = check_precision(precision, device)
    distributed.setup(device)
    return device, precision


def _rank0_first(make):
    """``make()`` on rank 0, then on the others once it is done (they reuse what it wrote)."""
    if not distributed.is_main():
        distributed.barrier()  # rank 0 is done
        return make()
    out = make()
    distributed.barrier()
    return out


def pretrain_waypoints(profile: str, seed: int = 0, poses: int | None = None, epochs: int | None = None,
                       workers: int = 2, progress: bool = True, device="auto", precision: str = "fp32") -> dict:
    from dgnav.mapping.waypoint_data import WaypointDataConfig, generate_pairs
    from dgnav.train.waypoints import WaypointTrainConfig, oracle_metrics, train_waypoint_predictor

    device, precision = _devices(device, precision)
    paths = RunPaths(profile)
    out = paths.base / "waypoints"
    poses_per_split = (poses, max(poses // 4, 8)) if poses else get_profile(profile).waypoint_poses
    n = dict(zip(("train", "val_unseen"), poses_per_split))
    pairs = _rank0_first(lambda: {split: generate_pairs(paths.benchmark, split, out / f"pairs_{split}.npz",
                                                        WaypointDataConfig(poses_per_scene=n[split], seed=seed),
                                                        workers=workers, progress=progress and distributed.is_main())
                                  for split in n})
    config = WaypointTrainConfig.for_profile(profile, seed=seed, **({"epochs": epochs} if epochs else {}))
    history = train_waypoint_predictor(pairs["train"], pairs["val_unseen"], out, config, progress=progress,
                                       device=device, precision=precision)
    result = {"learned": {k[4:]: v for k, v in history["epochs"][-1].items() if k.startswith("val_")},
              "oracle": oracle_metrics(pairs["val_unseen"]), "seed": seed, "history": history["epochs"]}
    if distributed.is_main():
        write_json(out / "metrics.json", json_safe(result))
    return result


def pretrain_view_encoder(profile: str, seed: int = 0, poses: int | None = None, epochs: int | None = None,
                          workers: int = 2, progress: bool = True, device="auto", precision: str = "fp32") -> dict:
    from dgnav.data.view_labels import ViewDataConfig, generate_views
    from dgnav.train.view_encoder import ViewTrainConfig, train_view_encoder

    device, precision = _devices(device, precision)
    paths = RunPaths(profile)
    out = paths.base / "view_encoder"
    poses_per_split = (poses, max(poses // 4, 2)) if poses else get_profile(profile).view_poses
    n = dict(zip(("train", "val_unseen"), poses_per_split))
    views = _rank0_first(lambda: {split: generate_views(paths.benchmark, split, out / f"views_{split}.npz",
                                                        ViewDataConfig(poses_per_scene=n[split], seed=seed),
                                                        workers=workers, progress=progress and distributed.is_main())
                                  for split in n})
    config = ViewTrainConfig.for_profile(profile, seed=seed, **({"epochs": epochs} if epochs else {}))
    history = train_view_encoder(views["train"], views["val_unseen"], out, config, progress=progress,
                                 device=device, precision=precision)
    result = {"val_unseen": {k[4:]: v for k, v in history["epochs"][-1].items() if k.startswith("val_")},
              "seed": seed, "history": history["epochs"]}
    if distributed.is_main():
        write_json(out / "metrics.json", json_safe(result))
    return result
