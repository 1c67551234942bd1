"""Read a built benchmark: scenes, navigation graphs, navmeshes and episode splits.

``Benchmark(root)`` opens the folder :func:`dgnav.data.benchmark.build_benchmark` wrote
(it must hold a ``manifest.json``: a build without one is incomplete). Scenes, graphs and
navmeshes are loaded on first use and cached. Episode splits are parsed and checked once per
process and file version (:func:`split_dataset`): a Stage A collection's shards each open a new
``Benchmark`` in a worker that runs several of them, and the quick train split takes ~0.9 s to parse.
"""

from __future__ import annotations

import copy
import gzip
import json
from collections import OrderedDict
from functools import cached_property
from pathlib import Path

import numpy as np

from dgnav.data import coords
from dgnav.data.episode import Episode, load_dataset, load_gt
from dgnav.errors import DatasetError
from dgnav.sim.navgraph import NavGraph
from dgnav.sim.navmesh import NavMesh
from dgnav.sim.scene_spec import SceneSpec

DATASETS = ("R2R_CE", "RxR_CE")
_PARSED: OrderedDict[tuple, tuple[tuple[Episode, ...], dict | None]] = OrderedDict()  # file version -> parsed


def split_dataset(path: Path) -> tuple[list[Episode], dict | None]:
    """:func:`~dgnav.data.episode.load_dataset` of ``path``, remembered for the last few files read by
    this process, each under its (path, size, modification time): a rewritten file is read again.
    The episodes (frozen) are shared between the lists it returns."""
    try:
        st = path.stat()
    except FileNotFoundError:
        return load_dataset(path)  # its error names the file
    key = (str(path.resolve()), st.st_size, st.st_mtime_ns)
    if key not in _PARSED:
        episodes, vocab = load_dataset(path)
        _PARSED[key] = (tuple(episodes), vocab)
        while len(_PARSED) > 8:
            _PARSED.popitem(last=False)
    _PARSED.move_to_end(key)
    episodes, vocab = _PARSED[key]
    return list(episodes), vocab


class Benchmark:
    def __init__(self, root: str | Path):
        self.root = Path(root)
        if not (self.root / "manifest.json").exists():
            raise DatasetError(f"{self.root}: no manifest.json (build the benchmark first: "
                               f"dgnav build-benchmark --profile ...)")
        self._scenes: dict[str, SceneSpec] = {}
        self._graphs: dict[str, NavGraph] = {}
        self._navmeshes: dict[str, NavMesh] = {}

    @cached_property
    def manifest(self) -> dict:
        return json.loads((self.root / "manifest.json").read_text())

    def scene_ids(self, split: str) -> list[str]:
        """Scene ids of a split (val_seen shares the train scenes)."""
        key = "train" if split == "val_seen" else split
        if key not in self.manifest["scenes"]:
            raise DatasetError(f"{self.root}: unknown split {split!r}")
        return list(self.manifest["scenes"][key])

    def _read(self, name: str) -> str:
        path = self.root / "scenes" / name
        if not path.exists():
            raise DatasetError(f"{path}: missing from the benchmark")
        return gzip.decompress(path.read_bytes()).decode()

    def scene(self, scene_id: str) -> SceneSpec:
        if scene_id not in self._scenes:
            self._scenes[scene_id] = SceneSpec.from_json(self._read(f"{scene_id}.json.gz"))
        return self._scenes[scene_id]

    def scenes(self, scene_ids) -> dict[str, SceneSpec]:
        return {s: self.scene(s) for s in scene_ids}

    def navgraph(self, scene_id: str) -> NavGraph:
        if scene_id not in self._graphs:
            self._graphs[scene_id] = NavGraph.from_json(self._read(f"{scene_id}.navgraph.json.gz"))
        return self._graphs[scene_id]

    def navmesh(self, scene_id: str, agent_radius_m: float = 0.1) -> NavMesh:
        key = f"{scene_id}@{agent_radius_m}"
        if key not in self._navmeshes:
            self._navmeshes[key] = NavMesh.from_scene(self.scene(scene_id), agent_radius_m)
        return self._navmeshes[key]

    def split_path(self, dataset: str, split: str) -> Path:
        if dataset not in DATASETS:
            raise DatasetError(f"unknown dataset {dataset!r}; choose from {DATASETS}")
        return self.root / dataset / split / f"{split}.json.gz"

    def episodes(self, dataset: str, split: str) -> list[Episode]:
        return split_dataset(self.split_path(dataset, split))[0]

    def gt_path(self, dataset: str, split: str) -> Path:
        return self.split_path(dataset, split).with_name(f"{split}_gt.json.gz")

    def gt_locations(self, dataset: str, split: str) -> dict[str, np.ndarray]:
        """str(episode_id) -> the ground-truth follower's positions (K, 2), floor frame."""
        path = self.gt_path(dataset, split)
        return {eid: coords.from_habitat_path(v["locations"]) for eid, v in load_gt(path).items()}

    def vocab(self, dataset: str) -> dict | None:
        vocab = split_dataset(self.split_path(dataset, "train"))[1]
        return copy.deepcopy(vocab)  # the remembered one stays as read
