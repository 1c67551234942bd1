"""Augmented train paths: more R2R-style paths in the train houses, for Stage A (ours).

The benchmark's train split holds ``r2r_train_paths`` paths per train house (quick: 20). More
are cheap to make where the houses are: the benchmark's own sampler
(:func:`dgnav.data.benchmark.path_records`: start hubs on the navigation graph, 5-20 m of geodesic
distance, the ground-truth follower must reach the goal) draws ``paths_per_scene`` new start / goal
pairs per train house, skipping every pair the benchmark already uses in that house (its train
and val_seen paths), and its instruction generator writes ``instructions_per_path`` instructions
for each. This is speaker augmentation as R2R agents use it (EnvDrop, Prevalent), with the
benchmark's generator as the speaker. Only train houses are used; val_unseen and test houses are
never read.

Output: one episodes file in the benchmark's format (``*.json.gz`` with the benchmark's
vocabulary, written atomically), string ids ``aug{k}`` (paths) and ``aug{k}_{n}`` (episodes) that
never meet the benchmark's integer ids, and beside it ``*.meta.json``: the config and the sha256 of
the benchmark's manifest. An existing file is reused when its meta matches; one made from another
benchmark or config is an error. The same benchmark and config give byte-identical files.
No torch here.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from dgnav.data.benchmark import BenchmarkConfig, episodes_of, path_records
from dgnav.data.episode import Episode, load_episodes, save_episodes
from dgnav.data.scene_jobs import run_scene_jobs
from dgnav.data.store import Benchmark
from dgnav.data.vocab import Vocab
from dgnav.errors import ConfigError, DatasetError
from dgnav.io import sha256_file, write_json

STYLES = {"R2R_CE": "r2r"}
ID_PREFIX = "aug"


@dataclass(frozen=True)
class AugmentPathsConfig:
    paths_per_scene: int = 40
    instructions_per_path: int = 3
    seed: int = 0

    def __post_init__(self):
        if self.paths_per_scene < 1 or self.instructions_per_path < 1:
            raise ConfigError(f"AugmentPathsConfig needs paths_per_scene and instructions_per_path >= 1, got "
                              f"{self.paths_per_scene}, {self.instructions_per_path}")


def benchmark_config(bench: Benchmark) -> BenchmarkConfig:
    """The config the benchmark was built with (from its manifest)."""
    d = bench.manifest["config"]
    return BenchmarkConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in d.items()})


def used_pairs(bench: Benchmark, dataset: str) -> dict[str, set[tuple[int, int]]]:
    """scene id -> (start node, goal node) of every train and val_seen path of the benchmark there."""
    out: dict[str, set[tuple[int, int]]] = {}
    for split in ("train", "val_seen"):
        for e in bench.episodes(dataset, split):
            graph = bench.navgraph(e.scene_id)
            out.setdefault(e.scene_id, set()).add((graph.nearest_node(e.start_xy), graph.nearest_node(e.goal_xy)))
    return out


def _scene_paths(args) -> list:
    root, dataset, scene_index, scene_id, used, cfg = args
    bench = Benchmark(root)
    bcfg = benchmark_config(bench)
    rng = np.random.default_rng([bcfg.seed, cfg.seed, scene_index, 77])  # 77: never a benchmark stream
    return path_records(bench.scene(scene_id), bench.navmesh(scene_id), bench.navgraph(scene_id), rng, "train",
                        STYLES[dataset], cfg.paths_per_scene, cfg.instructions_per_path, bcfg, used)


def augmented_paths(bench_root, dataset: str, out_path, config: AugmentPathsConfig | None = None,
                    workers: int = 1, progress: bool = True) -> list[Episode]:
    """Write the augmented train episodes to ``out_path`` (or reuse them, when it exists with a
    matching meta); returns them."""
    cfg = config or AugmentPathsConfig()
    if dataset not in STYLES:
        raise ConfigError(f"augmented paths: only {sorted(STYLES)} (an RxR path needs its reference-path "
                          f"teacher's ground truth), got {dataset!r}")
    out_path = Path(out_path)
    bench = Benchmark(bench_root)
    meta = {"dataset": dataset, "config": asdict(cfg), "benchmark": sha256_file(bench.root / "manifest.json")}
    meta_path = out_path.with_name(out_path.name.split(".")[0] + ".meta.json")
    if out_path.exists() and meta_path.exists():
        if json.loads(meta_path.read_text()) != meta:
            raise ConfigError(f"{out_path}: made from another benchmark or config ({meta_path}); delete both "
                              f"files to make them again")
        return load_episodes(out_path)
    scenes = bench.scene_ids("train")
    used = used_pairs(bench, dataset)
    jobs = [(str(bench.root), dataset, k, s, used.get(s, set()), cfg) for k, s in enumerate(scenes)]
    records = [r for rs in run_scene_jobs(_scene_paths, jobs, workers, f"augmented paths [{dataset}]", progress)
               for r in rs]
    if not records:
        raise DatasetError(f"{bench.root}: no augmented path could be sampled in the {len(scenes)} train houses")
    vocab = bench.vocab(dataset)
    if vocab is None:
        raise DatasetError(f"{bench.split_path(dataset, 'train')}: no instruction_vocab to encode instructions with")
    episodes, _ = episodes_of(records, Vocab.from_dict(vocab), benchmark_config(bench).goal_radius_m, ID_PREFIX)
    save_episodes(out_path, episodes, vocab)
    write_json(meta_path, meta)  # last: an episodes file without its meta is made again
    return episodes
