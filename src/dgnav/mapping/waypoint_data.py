"""(depth panorama, heatmap) training pairs for the waypoint predictor, from benchmark scenes.

Poses follow ETPNav's CWP data: positions on the scene's navigation graph, here jittered by up
to ``jitter_m`` (so the predictor also sees the off-node positions an agent stops at), with
uniform random headings. Per pose the 12-view depth panorama is rendered at the agent's
resolution and area-downsampled to ``input_px`` (:func:`pool_depth`, the same reduction the
network applies to its input); the target is :func:`~dgnav.mapping.heatmap.ground_truth_heatmap`,
and the ground-truth waypoints themselves are kept for the matching metrics.

A split's pairs are one ``.npz`` (written atomically): ``depth`` (N, 12, P, P) float16 metres,
``heatmap`` (N, 120, 12) float16, ``targets`` (N, T, 2) float32 (angle bin, distance bin;
NaN padding), ``pose`` (N, 3) float32 [x, y, heading], ``scene`` (N,) int16 index into
``scene_ids``. No torch here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dgnav.data.scene_jobs import is_current, load_npz, run_scene_jobs, save_npz, scene_meta
from dgnav.data.store import Benchmark
from dgnav.errors import ConfigError
from dgnav.mapping.heatmap import HeatmapConfig, free_range_m, render_heatmap, target_waypoints
from dgnav.sim.world import World, WorldConfig

MAX_TARGETS = 24  # one per 15-degree sector


@dataclass(frozen=True)
class WaypointDataConfig:
    poses_per_scene: int = 200
    jitter_m: float = 0.3
    input_px: int = 32
    seed: int = 0
    world: WorldConfig = field(default_factory=WorldConfig)
    heatmap: HeatmapConfig = field(default_factory=HeatmapConfig)

    def __post_init__(self):
        if self.poses_per_scene < 1:
            raise ConfigError(f"WaypointDataConfig.poses_per_scene must be >= 1, got {self.poses_per_scene}")
        if self.jitter_m < 0:
            raise ConfigError(f"WaypointDataConfig.jitter_m must be >= 0, got {self.jitter_m}")
        if self.world.resolution_px % self.input_px:
            raise ConfigError(f"WaypointDataConfig.input_px ({self.input_px}) must divide the render resolution "
                              f"({self.world.resolution_px})")


def pool_depth(depth: np.ndarray, input_px: int) -> np.ndarray:
    """Area-downsample depth (..., H, W) to (..., input_px, input_px); H must be a multiple."""
    h = depth.shape[-1]
    f = h // input_px
    if f * input_px != h:
        raise ConfigError(f"pool_depth: {h} px is not a multiple of {input_px}")
    shape = depth.shape[:-2] + (input_px, f, input_px, f)
    return depth.reshape(shape).mean(axis=(-3, -1))


def sample_poses(bench: Benchmark, scene_id: str, n: int, jitter_m: float, rng) -> np.ndarray:
    """(n, 3) navigable [x, y, heading] near navigation-graph nodes."""
    nav, graph = bench.navmesh(scene_id), bench.navgraph(scene_id)
    out = []
    while len(out) < n:
        node = graph.nodes[int(rng.integers(graph.num_nodes))]
        r, a = jitter_m * math.sqrt(rng.random()), rng.uniform(-math.pi, math.pi)
        p = node + r * np.array([math.cos(a), math.sin(a)])
        if nav.is_navigable(p) and nav.segment_navigable(node, p):
            out.append((p[0], p[1], rng.uniform(-math.pi, math.pi)))
    return np.array(out, float)


def _scene_pairs(args):
    root, scene_id, index, cfg = args
    bench = Benchmark(root)
    rng = np.random.default_rng([cfg.seed, index, 7])
    poses = sample_poses(bench, scene_id, cfg.poses_per_scene, cfg.jitter_m, rng)
    nav, graph = bench.navmesh(scene_id), bench.navgraph(scene_id)
    hc = cfg.heatmap
    n = len(poses)
    depth = np.empty((n, 12, cfg.input_px, cfg.input_px), np.float16)
    heat = np.empty((n, hc.angle_bins, hc.distance_bins), np.float16)
    targets = np.full((n, MAX_TARGETS, 2), np.nan, np.float32)
    with World(bench.scene(scene_id), cfg.world) as world:
        for k, (x, y, h) in enumerate(poses):
            depth[k] = pool_depth(world.render_panorama((x, y), h).depth, cfg.input_px)
            t = target_waypoints(nav, graph, (x, y), h, hc)
            heat[k] = render_heatmap(t, free_range_m(nav, (x, y), h, hc), hc)
            targets[k, :len(t)] = t[:MAX_TARGETS]
    return depth, heat, targets, poses.astype(np.float32)


def generate_pairs(bench_root: str | Path, split: str, out_path: str | Path, config: WaypointDataConfig,
                   workers: int = 1, progress: bool = True) -> Path:
    """Render and label ``config.poses_per_scene`` poses per scene of ``split``; write one npz.

    An existing file with the same config is kept (delete it to regenerate)."""
    out_path = Path(out_path)
    meta = scene_meta(bench_root, split, config)
    if is_current(out_path, meta):
        return out_path
    bench = Benchmark(bench_root)
    scene_ids = bench.scene_ids(split)
    jobs = [(str(bench.root), s, k, config) for k, s in enumerate(scene_ids)]
    parts = run_scene_jobs(_scene_pairs, jobs, workers, f"waypoint pairs [{split}]", progress)
    arrays = {name: np.concatenate([p[k] for p in parts]) for k, name in enumerate(("depth", "heatmap", "targets",
                                                                                      "pose"))}
    arrays["scene"] = np.repeat(np.arange(len(parts), dtype=np.int16), [len(p[0]) for p in parts])
    arrays["scene_ids"] = np.array(scene_ids)
    return save_npz(out_path, arrays, meta)


def load_pairs(path: str | Path) -> dict[str, np.ndarray]:
    return load_npz(path, ("depth", "heatmap", "targets", "pose", "scene", "scene_ids", "meta"),
                    "waypoint pairs")


def heatmap_metrics(heats: np.ndarray, targets: np.ndarray, config: HeatmapConfig | None = None,
                    threshold: float | None = 5.0, radius_m: float = 0.5) -> dict[str, float]:
    """Waypoint metrics of heatmaps (N, 120, 12) against ground-truth targets (N, T, 2).

    Candidates are the circular-NMS peaks above ``threshold`` (None: the top 5); they are matched one-to-one to
    the true waypoints within ``radius_m`` (Hungarian). ``matched_frac`` = matched / true,
    ``matched_frac_top5`` = matched / min(true, 5) (NMS keeps at most 5), ``precision`` =
    matched / candidates, ``error_m`` = mean distance of matched pairs.
    """
    from dgnav.mapping.heatmap import circular_nms, match_waypoints, peaks_to_polar, polar_to_xy

    c = config or HeatmapConfig()
    n_true = n_pred = n_match = n_cap = 0
    errors = []
    for heat, tgt in zip(heats, targets):
        tgt = tgt[np.isfinite(tgt[:, 0])]
        true_xy = polar_to_xy((0.0, 0.0), 0.0, *c.bin_to_polar(tgt[:, 0], tgt[:, 1]))
        pred_xy = polar_to_xy((0.0, 0.0), 0.0, *peaks_to_polar(circular_nms(heat, c, threshold), c))
        m, d = match_waypoints(pred_xy, true_xy, radius_m)
        n_true += len(true_xy)
        n_pred += len(pred_xy)
        n_cap += min(len(true_xy), c.max_candidates)
        n_match += m
        errors += d
    n = max(len(heats), 1)
    return {"matched_frac": n_match / max(n_true, 1), "matched_frac_top5": n_match / max(n_cap, 1),
            "precision": n_match / max(n_pred, 1), "error_m": float(np.mean(errors)) if errors else math.nan,
            "candidates": n_pred / n, "true_waypoints": n_true / n, "poses": len(heats)}
