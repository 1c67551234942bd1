"""Pretrain the quick view encoder with door labels as well, for a Stage A on its features.

    cd RUN_ROOT && python /path/to/experiments/door_encoder.py

RUN_ROOT/runs/quick must hold (or link) benchmark/. The quick encoder's views and poses
(14 panoramas per train house, 10 per val_unseen house, seed 0) are rendered again with three more
labels: a door frame covers >= 1 % of the view's left / centre / right third. The loss adds a BCE
head for them to ``pretraining_loss``. Written: runs/quick/view_encoder/view_encoder.pt, a plain
``ViewEncoder`` (the door head is dropped), which Stage A and the evaluations then use.
"""
import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from dgnav import checkpoint as ckpt_io
from dgnav.data.scene_jobs import run_scene_jobs
from dgnav.data.store import Benchmark
from dgnav.data.view_labels import view_labels
from dgnav.mapping.waypoint_data import sample_poses
from dgnav.model.view_encoder import ViewEncoder, pretraining_loss
from dgnav.run_paths import RunPaths
from dgnav.sim import semantics
from dgnav.sim.world import World, WorldConfig
from dgnav.train.loop import FitSpec, fit
from dgnav.train.view_encoder import ViewTrainConfig, average_precision, evaluate_view_encoder

DOOR = semantics.CATEGORIES.index("door frame")
SIDES = ("left", "centre", "right")


def door_thirds(category: np.ndarray) -> np.ndarray:
    """(V, P, P) category ids -> (V, 3) bool: door frame on >= 1 % of each third's pixels."""
    door, p = category == DOOR, category.shape[2]
    return np.stack([door[:, :, a * p // 3:(a + 1) * p // 3].mean((1, 2)) for a in range(3)], 1) >= 0.01


def scene_views(args):
    root, scene_id, index, n = args
    bench = Benchmark(root)
    spec = bench.scene(scene_id)
    rng = np.random.default_rng([0, index, 11])  # the poses of dgnav.data.view_labels, seed 0
    out = {k: [] for k in ("rgb", "depth", "categories", "colors", "room", "doors")}
    with World(spec, WorldConfig()) as world:
        for x, y, h in sample_poses(bench, scene_id, n, 0.3, rng):
            views = world.render_panorama((x, y), h)
            cats, cols, room = view_labels(views, spec, (x, y))
            for key, value in (("rgb", views.rgb), ("depth", views.depth.astype(np.float16)), ("categories", cats),
                               ("colors", cols), ("room", np.full(len(cats), room, np.int8)),
                               ("doors", door_thirds(views.category))):
                out[key].append(value)
    return {k: np.concatenate(v) for k, v in out.items()}


def render(bench, split, n):
    jobs = [(str(bench.root), s, k, n) for k, s in enumerate(bench.scene_ids(split))]
    parts = run_scene_jobs(scene_views, jobs, 2, f"views [{split}]", False)
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def main():
    paths = RunPaths("quick")
    bench = Benchmark(paths.benchmark)
    train, val = render(bench, "train", 14), render(bench, "val_unseen", 10)
    print("views", len(train["room"]), len(val["room"]), "door thirds prevalence", train["doors"].mean(0).round(3))
    cfg = ViewTrainConfig.for_profile("quick")
    torch.manual_seed(cfg.seed)
    model = ViewEncoder(cfg.model)
    model.add_module("door_head", nn.Linear(cfg.model.feature_dim, len(SIDES)))
    t = {k: torch.from_numpy(v) for k, v in train.items()}
    depth, room, doors = t["depth"].float(), t["room"].long(), t["doors"].float()

    def batch_loss(idx):
        f = model(t["rgb"][idx], depth[idx])
        return (pretraining_loss(model.heads(f), t["categories"][idx], t["colors"][idx], room[idx])
                + F.binary_cross_entropy_with_logits(model.door_head(f), doors[idx]))

    def evaluate():
        metrics = evaluate_view_encoder(model, val)
        with torch.no_grad():
            scores = torch.cat([model.door_head(model(torch.from_numpy(val["rgb"][i:i + 256]),
                                                      torch.from_numpy(val["depth"][i:i + 256].astype(np.float32))))
                                for i in range(0, len(val["room"]), 256)]).numpy()
        for a, side in enumerate(SIDES):
            metrics[f"door_{side}_ap"] = average_precision(scores[:, a], val["doors"][:, a])
        return {f"val_{k}": v for k, v in metrics.items()}

    out = paths.base / "view_encoder"
    spec = FitSpec("view_encoder", cfg.model.to_dict(), cfg.to_dict() | {"data": "door labels"}, cfg.epochs,
                   cfg.batch_size, cfg.lr, cfg.weight_decay, cfg.seed, "door_encoder.pt")
    last = fit(model, len(room), batch_loss, evaluate, out, spec, False)["epochs"][-1]
    print({k: round(v, 3) for k, v in last.items() if "map" in k or "door" in k or "room_acc" in k})
    state = {k: v for k, v in model.state_dict().items() if not k.startswith("door_head")}
    ckpt_io.save_checkpoint(out / "view_encoder.pt", {"kind": "view_encoder", "model": state,
                                                      "model_config": cfg.model.to_dict(), "step": cfg.epochs})


if __name__ == "__main__":
    main()
