"""The benchmark builder: houses, R2R-style and RxR-style episodes, splits, manifest.

Splits follow R2R-CE: ``train``, ``val_seen`` (train scenes, new paths), ``val_unseen`` and
``test`` (scenes of their own). Per scene, start *hubs* are drawn on the navigation graph and
several paths leave each hub for different goals, so the goal cannot be guessed without the
instruction. A path is the shortest node path on the navigation graph; it is kept if its
start-goal geodesic distance falls in the style's range and the ground-truth follower
(:mod:`dgnav.data.follower`) reaches its goal. R2R-style train and val_seen paths get several instructions each
(episodes sharing a ``trajectory_id``); in the quick profile val_unseen and test paths get one
(so episodes are independent draws of a path; the full profile keeps R2R-CE's three, and the
statistics resample whole paths either way); RxR-style paths one longer instruction.

Output (under ``out_dir``)::

    scenes/{scene_id}.json.gz  scenes/{scene_id}.navgraph.json.gz
    R2R_CE/{split}/{split}.json.gz  R2R_CE/{split}/{split}_gt.json.gz
    RxR_CE/{split}/{split}.json.gz  RxR_CE/{split}/{split}_gt.json.gz
    manifest.json  (config, counts and the sha256 of every file; written last)

Every file is written atomically and each split directory is moved into place whole, so a
killed build never leaves a half-written split; the same config gives byte-identical files.
"""

from __future__ import annotations

import math
import os
import shutil
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from scipy.sparse.csgraph import dijkstra

from dgnav.data import coords
from dgnav.data.episode import Episode, Goal, Instruction, save_episodes, save_gt
from dgnav.data.follower import follow_path
from dgnav.data.instructions import generate_instruction
from dgnav.data.path_facts import analyse_path
from dgnav.data.scene_jobs import run_scene_jobs
from dgnav.data.vocab import Vocab
from dgnav.errors import ConfigError
from dgnav.io import sha256_file, write_json
from dgnav.profiles import get_profile
from dgnav.sim.floorplan import generate_house
from dgnav.sim.navgraph import build_navgraph
from dgnav.sim.navmesh import NavMesh
from dgnav.validation import check_field_types

SPLITS = ("train", "val_seen", "val_unseen", "test")
# Bumped whenever a build of the same profile gives other episodes; the manifest records it and
# every results page names it. 2: quick val_unseen / test in 16 houses with one instruction per
# R2R path (4 houses x 20 paths x 3 instructions before), RxR-CE val_unseen 12 paths a house (8 before).
BENCHMARK_VERSION = 2
SPLIT_SEED_OFFSET = {"train": 0, "val_unseen": 10_000, "test": 20_000}


@dataclass(frozen=True)
class BenchmarkConfig:
    """Sizes of a benchmark build. Path counts are per scene. The defaults are the quick profile's
    (:mod:`dgnav.profiles` holds every profile's; :meth:`for_profile`)."""

    profile: str = "quick"
    seed: int = 0
    train_scenes: int = 36
    val_unseen_scenes: int = 16  # unseen houses are the unit a result generalises over
    test_scenes: int = 16
    r2r_train_paths: int = 20  # quick: 720 paths in 36 houses (12 x 60 read the instruction far less)
    r2r_val_seen_paths: int = 2
    r2r_unseen_paths: int = 15  # quick: 240 val_unseen paths in 16 houses
    r2r_instructions_per_path: int = 3  # train and val_seen
    r2r_unseen_instructions_per_path: int = 1  # val_unseen and test: one episode per path
    rxr_train_paths: int = 8
    rxr_val_seen_paths: int = 1
    rxr_unseen_paths: int = 12  # quick: RxR-CE val_unseen >= 150 episodes (some houses hold fewer)
    r2r_geodesic_m: tuple[float, float] = (5.0, 20.0)
    rxr_geodesic_m: tuple[float, float] = (12.0, 35.0)
    paths_per_hub: int = 4
    goal_radius_m: float = 3.0
    max_follow_steps: int = 2000

    def __post_init__(self):
        check_field_types(self)
        for name, value in asdict(self).items():
            if isinstance(value, int) and value < 0:
                raise ConfigError(f"BenchmarkConfig.{name} must be >= 0, got {value}")
        if self.train_scenes < 1:
            raise ConfigError("BenchmarkConfig.train_scenes must be >= 1")
        if self.goal_radius_m <= 0 or self.max_follow_steps < 1:
            raise ConfigError(f"BenchmarkConfig needs goal_radius_m > 0 and max_follow_steps >= 1, got "
                              f"{self.goal_radius_m} and {self.max_follow_steps}")
        for name in ("r2r_geodesic_m", "rxr_geodesic_m"):
            lo, hi = getattr(self, name)
            if not 0 < lo < hi:
                raise ConfigError(f"BenchmarkConfig.{name} must be (lo, hi) with 0 < lo < hi, got {(lo, hi)}")
        for name in ("r2r_instructions_per_path", "r2r_unseen_instructions_per_path", "paths_per_hub"):
            if getattr(self, name) < 1:
                raise ConfigError(f"BenchmarkConfig.{name} must be >= 1, got {getattr(self, name)}")

    @classmethod
    def for_profile(cls, profile: str, **overrides) -> BenchmarkConfig:
        """The profile's build (its sizes: :class:`dgnav.profiles.BenchmarkSizes`), with ``overrides``."""
        return cls(profile=profile, **{**asdict(get_profile(profile).benchmark), **overrides})

    def scene_seeds(self, split: str) -> list[int]:
        n = {"train": self.train_scenes, "val_unseen": self.val_unseen_scenes, "test": self.test_scenes}[split]
        base = self.seed * 100_000 + SPLIT_SEED_OFFSET[split]
        return [base + k for k in range(n)]


@dataclass(frozen=True)
class _PathRecord:
    """One sampled path with its instructions (ids are assigned later, in scene order)."""

    split: str
    style: str
    scene_id: str
    start_xy: tuple[float, float]
    heading_rad: float
    goal_xy: tuple[float, float]
    reference: tuple[tuple[float, float], ...]
    geodesic_m: float
    texts: tuple[str, ...]
    locations: tuple[tuple[float, float], ...]
    actions: tuple[int, ...]
    hub: int


def _sample_paths(nav: NavMesh, graph, rng, n_paths: int, dist_range, paths_per_hub: int,
                  exclude: set, max_follow_steps: int):
    """Up to ``n_paths`` (start node, goal node, follow result) with geodesic in range."""
    free = [k for k, kind in enumerate(graph.kinds) if kind in ("free", "junction")]
    if not free or n_paths == 0:
        return []
    n_hubs = max(1, math.ceil(n_paths / paths_per_hub))
    hubs = [free[int(k)] for k in rng.choice(len(free), size=min(n_hubs, len(free)), replace=False)]
    graph_dist = dijkstra(graph.adjacency(), indices=hubs)
    lo, hi = dist_range
    out, tries = [], 0
    while len(out) < n_paths and tries < 20 * n_paths:
        tries += 1
        h = len(out) % len(hubs)
        start = hubs[h]
        cands = [g for g in free if lo <= graph_dist[h, g] <= hi * 1.3 and (start, g) not in exclude]
        if not cands:
            continue
        goal = cands[int(rng.integers(len(cands)))]
        geo = nav.geodesic_distance(graph.nodes[start], graph.nodes[goal])
        if not lo <= geo <= hi:
            continue
        heading = float(rng.uniform(-math.pi, math.pi))
        path = graph.nodes[graph.shortest_node_path(start, goal)]
        follow = follow_path(nav, path[0], heading, path, max_steps=max_follow_steps)
        if not follow.reached:
            continue
        exclude.add((start, goal))
        out.append((start, goal, geo, heading, path, follow))
    return out


def path_records(spec, nav: NavMesh, graph, rng, split: str, style: str, n_paths: int, n_instructions: int,
                 cfg: BenchmarkConfig, exclude: set) -> list[_PathRecord]:
    """Up to ``n_paths`` sampled paths of one style in a scene, each with ``n_instructions``
    generated instructions; the (start node, goal node) pairs in ``exclude`` are skipped, and the
    new ones are added to it."""
    dist = cfg.r2r_geodesic_m if style == "r2r" else cfg.rxr_geodesic_m
    records = []
    for start, _, geo, heading, path, follow in _sample_paths(nav, graph, rng, n_paths, dist, cfg.paths_per_hub,
                                                             exclude, cfg.max_follow_steps):
        facts = analyse_path(spec, path, heading)
        texts = tuple(generate_instruction(facts, rng, style).text for _ in range(n_instructions))
        records.append(_PathRecord(
            split, style, spec.scene_id, tuple(map(float, path[0])), heading, tuple(map(float, path[-1])),
            tuple(tuple(map(float, p)) for p in path), float(geo), texts,
            tuple(tuple(map(float, p)) for p in follow.positions), follow.actions, start))
    return records


def _build_scene(args) -> tuple[dict, list[_PathRecord]]:
    """Generate one scene and all its paths for the splits it serves (runs in a worker)."""
    seed, role, cfg = args
    spec = generate_house(seed)
    nav = NavMesh.from_scene(spec)
    graph = build_navgraph(spec, nav)
    plan = {
        "train": [("train", "r2r", cfg.r2r_train_paths), ("val_seen", "r2r", cfg.r2r_val_seen_paths),
                  ("train", "rxr", cfg.rxr_train_paths), ("val_seen", "rxr", cfg.rxr_val_seen_paths)],
        "val_unseen": [("val_unseen", "r2r", cfg.r2r_unseen_paths), ("val_unseen", "rxr", cfg.rxr_unseen_paths)],
        "test": [("test", "r2r", cfg.r2r_unseen_paths), ("test", "rxr", cfg.rxr_unseen_paths)],
    }[role]
    records, used = [], {"r2r": set(), "rxr": set()}
    for split, style, n in plan:
        rng = np.random.default_rng([cfg.seed, seed, SPLITS.index(split), 0 if style == "r2r" else 1])
        n_instr = 1 if style == "rxr" else (cfg.r2r_instructions_per_path if split in ("train", "val_seen")
                                            else cfg.r2r_unseen_instructions_per_path)
        records += path_records(spec, nav, graph, rng, split, style, n, n_instr, cfg, used[style])
    return {"spec": spec.to_json(), "graph": graph.to_json(), "scene_id": spec.scene_id}, records


def _r(v: float) -> float:
    return round(float(v), 4)


def episodes_of(records: list[_PathRecord], vocab: Vocab, goal_radius_m: float, id_prefix: str = ""):
    """(episodes, ground truth) of path records, ids counted from 1; with ``id_prefix``, string ids:
    trajectory ``{id_prefix}{k}``, episode ``{id_prefix}{k}_{n}``."""
    episodes, gt = [], {}
    for trajectory_id, rec in enumerate(records, start=1):
        if id_prefix:
            trajectory_id = f"{id_prefix}{trajectory_id}"
        for text in rec.texts:
            eid = f"{trajectory_id}_{len(episodes) + 1}" if id_prefix else len(episodes) + 1
            episodes.append(Episode(
                episode_id=eid, trajectory_id=trajectory_id, scene_id=rec.scene_id,
                start_position=tuple(_r(v) for v in coords.to_habitat_position(rec.start_xy)),
                start_rotation=tuple(_r(v) for v in coords.heading_to_quaternion(rec.heading_rad)),
                geodesic_distance=_r(rec.geodesic_m),
                goals=(Goal(tuple(_r(v) for v in coords.to_habitat_position(rec.goal_xy)), goal_radius_m),),
                reference_path=tuple(tuple(_r(v) for v in coords.to_habitat_position(p)) for p in rec.reference),
                instruction=Instruction(text, tuple(vocab.encode(text))),
                info={"start_hub": rec.hub}))
            gt[str(eid)] = {"locations": [[_r(v) for v in coords.to_habitat_position(p)] for p in rec.locations],
                            "actions": list(rec.actions),
                            "forward_steps": sum(a == 1 for a in rec.actions)}
    return episodes, gt


def _write_split(out_dir: Path, dataset: str, split: str, episodes, gt, vocab: Vocab) -> None:
    """Write a split into a staging folder, then move the folder into place whole."""
    staging = out_dir / ".staging" / dataset / split
    if staging.exists():
        shutil.rmtree(staging)
    save_episodes(staging / f"{split}.json.gz", episodes, vocab.to_dict())
    save_gt(staging / f"{split}_gt.json.gz", gt)
    final = out_dir / dataset / split
    final.parent.mkdir(parents=True, exist_ok=True)
    if final.exists():
        shutil.rmtree(final)
    os.replace(staging, final)


def build_benchmark(config: BenchmarkConfig, out_dir: str | Path, workers: int = 1,
                    progress: bool = True, force: bool = False) -> dict:
    """Build the benchmark into ``out_dir`` and return its manifest.

    If ``out_dir/manifest.json`` already records this config, nothing is rebuilt (unless
    ``force``). ``workers`` > 1 builds scenes in parallel processes with the same output.
    """
    import json

    out_dir = Path(out_dir)
    manifest_path = out_dir / "manifest.json"
    if manifest_path.exists() and not force:
        manifest = json.loads(manifest_path.read_text())
        if manifest.get("config") == _config_dict(config) and manifest.get("version") == BENCHMARK_VERSION:
            return manifest
    if manifest_path.exists():
        manifest_path.unlink()  # the old build is being replaced: it is no longer complete
    jobs = [(s, split, config) for split in ("train", "val_unseen", "test") for s in config.scene_seeds(split)]
    results = run_scene_jobs(_build_scene, jobs, workers, f"benchmark [{config.profile}] scenes", progress)
    for scene, _ in results:
        write_json(out_dir / "scenes" / f"{scene['scene_id']}.json.gz", json.loads(scene["spec"]))
        write_json(out_dir / "scenes" / f"{scene['scene_id']}.navgraph.json.gz", json.loads(scene["graph"]))
    records = [r for _, recs in results for r in recs]
    counts = {}
    for dataset, style in (("R2R_CE", "r2r"), ("RxR_CE", "rxr")):
        style_records = [r for r in records if r.style == style]
        vocab = Vocab.build(t for r in style_records if r.split == "train" for t in r.texts)
        for split in SPLITS:
            episodes, gt = episodes_of([r for r in style_records if r.split == split], vocab, config.goal_radius_m)
            _write_split(out_dir, dataset, split, episodes, gt, vocab)
            counts[f"{dataset}/{split}"] = len(episodes)
    shutil.rmtree(out_dir / ".staging", ignore_errors=True)
    files = sorted(p for p in out_dir.rglob("*") if p.is_file() and p.name != "manifest.json")
    manifest = {"version": BENCHMARK_VERSION, "config": _config_dict(config), "counts": counts,
                "scenes": {split: [f"house_{s:06d}" for s in config.scene_seeds(split)]
                           for split in ("train", "val_unseen", "test")},
                "files": {str(p.relative_to(out_dir)): sha256_file(p) for p in files}}
    write_json(manifest_path, manifest)
    return manifest


def _config_dict(config: BenchmarkConfig) -> dict:
    d = asdict(config)
    return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}
