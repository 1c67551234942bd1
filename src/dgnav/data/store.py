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
import zlib
from collections import OrderedDict
from collections.abc import Mapping
from functools import cached_property
from pathlib import Path
from types import MappingProxyType

import numpy as np

from dgnav.data import coords
from dgnav.data.episode import Episode, check_episode_in_scene, load_dataset, load_gt
from dgnav.errors import DatasetError, SceneError
from dgnav.sim.navgraph import NavGraph
from dgnav.sim.navmesh import NavMesh
from dgnav.sim.scene_spec import SceneSpec

DATASETS = ("R2R_CE", "RxR_CE")
PLANNING_STEPS = {"R2R_CE": 15, "RxR_CE": 25}  # each dataset's planning-step budget (docs/design.md 2.5)
TEACHERS = {"R2R_CE": "spl", "RxR_CE": "ndtw"}  # each dataset's teacher (dgnav.agent.teacher.make_teacher)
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
        self._gt: dict[tuple[str, str], dict[str, np.ndarray]] = {}

    @cached_property
    def manifest(self) -> dict:
        path = self.root / "manifest.json"
        try:
            data = json.loads(path.read_text())
        except (OSError, ValueError) as exc:  # json.JSONDecodeError and UnicodeDecodeError are ValueErrors
            raise DatasetError(f"{path}: not a readable JSON manifest ({exc})") from exc
        scenes = data.get("scenes") if isinstance(data, dict) else None
        if not isinstance(scenes, dict) or not all(isinstance(v, list) for v in scenes.values()):
            raise DatasetError(f"{path}: field 'scenes': expected an object of split -> list of house ids")
        return data

    def scene_ids(self, split: str) -> list[str]:
        """Scene ids of a split (val_seen shares the train scenes)."""
        key = "train" if split == "val_seen" else split
        if key not in self.manifest["scenes"]:
            raise DatasetError(f"{self.root}: unknown split {split!r}")
        return list(self.manifest["scenes"][key])

    def _parse(self, name: str, parse):
        """``parse`` of the text of the gzipped scene file ``name``: a :class:`DatasetError` naming the
        file when it is missing, a :class:`SceneError` naming it when it is not gzipped text or not
        what ``parse`` reads."""
        path = self.root / "scenes" / name
        if not path.exists():
            raise DatasetError(f"{path}: missing from the benchmark")
        try:
            return parse(gzip.decompress(path.read_bytes()).decode())
        except (SceneError, OSError, EOFError, ValueError, KeyError, TypeError, zlib.error) as exc:
            raise SceneError(f"{path}: {exc!r}") from exc

    def scene(self, scene_id: str) -> SceneSpec:
        if scene_id not in self._scenes:
            self._scenes[scene_id] = self._parse(f"{scene_id}.json.gz", SceneSpec.from_json)
        return self._scenes[scene_id]

    def scenes(self, scene_ids) -> dict[str, SceneSpec]:
        return {s: self.scene(s) for s in scene_ids}

    def navgraph(self, scene_id: str) -> NavGraph:
        if scene_id not in self._graphs:
            self._graphs[scene_id] = self._parse(f"{scene_id}.navgraph.json.gz", NavGraph.from_json)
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
        """The split's episodes; one whose scene is not a house of the split in the manifest is a
        :class:`DatasetError` naming the episode file, the episode and its scene."""
        path = self.split_path(dataset, split)
        episodes, known = split_dataset(path)[0], set(self.scene_ids(split))
        for e in episodes:
            if e.scene_id not in known:
                raise DatasetError(f"{path}: episode {e.episode_id!r}: field 'scene_id': {e.scene_id!r} is not a "
                                   f"{split} house of {self.root / 'manifest.json'}")
        return episodes

    def check_navigable(self, dataset: str, split: str, episodes) -> None:
        """:func:`~dgnav.data.episode.check_episode_in_scene` for each of ``episodes`` (of that split):
        start and goal navigable and connected, else a :class:`DatasetError` naming file and episode."""
        path = self.split_path(dataset, split)
        navmeshes = {s: self.navmesh(s) for s in sorted({e.scene_id for e in episodes})}
        for e in episodes:
            check_episode_in_scene(e, navmeshes, path)

    def gt_path(self, dataset: str, split: str) -> Path:
        return self.split_path(dataset, split).with_name(f"{split}_gt.json.gz")

    def gt_locations(self, dataset: str, split: str) -> Mapping[str, np.ndarray]:
        """str(episode_id) -> the ground-truth follower's positions (K, 2), floor frame; read once per
        split by this Benchmark (the teacher policy asks for it at every episode), handed out as a
        read-only view of that one copy."""
        if (dataset, split) not in self._gt:
            path = self.gt_path(dataset, split)
            self._gt[dataset, split] = {eid: coords.from_habitat_path(v["locations"])
                                        for eid, v in load_gt(path).items()}
        return MappingProxyType(self._gt[dataset, split])

    def vocab(self, dataset: str) -> dict | None:
        vocab = split_dataset(self.split_path(dataset, "train"))[1]
        return copy.deepcopy(vocab)  # the remembered one stays as read
