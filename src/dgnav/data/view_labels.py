"""Rendered views with labels the simulator gives for free, for pretraining the view encoder.

This stands in for the paper's CLIP-ViT pretraining (docs/design.md 2.4b): per view, which
object categories are visible, which colours those objects have, and the type of the room the
camera stands in. A category (or colour) counts as visible when its pixels cover at least
``min_fraction`` of the image. Poses are drawn as for the waypoint pairs (near navigation-graph
nodes, random headings); each pose contributes all 12 views of its panorama.

File (``.npz``, written atomically): ``rgb`` (N, P, P, 3) uint8, ``depth`` (N, P, P) float16
metres, ``categories`` (N, 18) bool over OBJECT_CATEGORIES, ``colors`` (N, 11) bool over
COLORS, ``room`` (N,) int8 over ROOM_TYPES, ``scene`` (N,) int16. No torch here.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dgnav.data.scene_jobs import is_current, load_npz, run_scene_jobs, save_npz, scene_meta
from dgnav.data.store import Benchmark
from dgnav.errors import ConfigError
from dgnav.mapping.waypoint_data import sample_poses
from dgnav.sim import semantics
from dgnav.sim.scene_spec import find_room
from dgnav.sim.world import World, WorldConfig

COLOR_NAMES = tuple(semantics.COLORS)
N_STRUCTURE = len(semantics.STRUCTURE_CATEGORIES)


@dataclass(frozen=True)
class ViewDataConfig:
    poses_per_scene: int = 40
    jitter_m: float = 0.3
    min_fraction: float = 0.01
    seed: int = 0
    world: WorldConfig = field(default_factory=WorldConfig)

    def __post_init__(self):
        if self.poses_per_scene < 1:
            raise ConfigError(f"ViewDataConfig.poses_per_scene must be >= 1, got {self.poses_per_scene}")
        if not 0 < self.min_fraction < 1:
            raise ConfigError(f"ViewDataConfig.min_fraction must be in (0, 1), got {self.min_fraction}")


def view_labels(views, spec, position, min_fraction: float = 0.01):
    """(categories (V, 18) bool, colors (V, 11) bool, room id) of rendered :class:`Views`."""
    v = views.category.shape[0]
    pixels = views.category[0].size
    cats = np.zeros((v, len(semantics.OBJECT_CATEGORIES)), bool)
    cols = np.zeros((v, len(COLOR_NAMES)), bool)
    color_of = {o.object_id + 1: COLOR_NAMES.index(o.color) for o in spec.objects}
    for k in range(v):
        counts = np.bincount(views.category[k].ravel(), minlength=len(semantics.CATEGORIES))
        cats[k] = counts[N_STRUCTURE:] >= min_fraction * pixels
        ids, n = np.unique(views.instance[k], return_counts=True)
        for i, c in zip(ids, n):
            if i > 0 and c >= min_fraction * pixels:
                cols[k, color_of[int(i)]] = True
    room = find_room(spec.rooms, position)
    room_id = semantics.ROOM_TYPES.index(room.room_type) if room else 0
    return cats, cols, room_id


def _scene_views(args):
    root, scene_id, index, cfg = args
    bench = Benchmark(root)
    spec = bench.scene(scene_id)
    rng = np.random.default_rng([cfg.seed, index, 11])
    poses = sample_poses(bench, scene_id, cfg.poses_per_scene, cfg.jitter_m, rng)
    out = {"rgb": [], "depth": [], "categories": [], "colors": [], "room": []}
    with World(spec, cfg.world) as world:
        for x, y, h in poses:
            views = world.render_panorama((x, y), h)
            cats, cols, room = view_labels(views, spec, (x, y), cfg.min_fraction)
            out["rgb"].append(views.rgb)
            out["depth"].append(views.depth.astype(np.float16))
            out["categories"].append(cats)
            out["colors"].append(cols)
            out["room"].append(np.full(len(cats), room, np.int8))
    return {k: np.concatenate(v) for k, v in out.items()}


def generate_views(bench_root: str | Path, split: str, out_path: str | Path, config: ViewDataConfig,
                   workers: int = 1, progress: bool = True) -> Path:
    """Render and label the views of ``split``'s scenes into one npz (kept if the config matches)."""
    out_path = Path(out_path)
    meta = scene_meta(bench_root, split, config)
    if is_current(out_path, meta):
        return out_path
    bench = Benchmark(bench_root)
    jobs = [(str(bench.root), s, k, config) for k, s in enumerate(bench.scene_ids(split))]
    parts = run_scene_jobs(_scene_views, jobs, workers, f"labelled views [{split}]", progress)
    data = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    data["scene"] = np.repeat(np.arange(len(parts), dtype=np.int16), [len(p["room"]) for p in parts])
    return save_npz(out_path, data, meta)


def load_views(path: str | Path) -> dict[str, np.ndarray]:
    return load_npz(path, ("rgb", "depth", "categories", "colors", "room", "scene", "meta"), "labelled views")
