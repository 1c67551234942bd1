"""VLN-CE episodes: schema, loading with validation, deterministic saving.

File layout (as VLN-CE's R2R-CE / RxR-CE): ``{split}.json.gz`` holds
``{"episodes": [...], "instruction_vocab": {...}}``; each episode has

=====================  ==================================================================
episode_id             int or str, unique in the file
trajectory_id          int or str (episodes sharing a path share it)
scene_id               str (ours: "house_000123"; VLN-CE: "mp3d/<scan>/<scan>.glb")
start_position         [x, y, z], Habitat frame (y up)
start_rotation         [x, y, z, w], unit quaternion
info                   {"geodesic_distance": metres, ...}
goals                  [{"position": [x, y, z], "radius": metres}, ...] (at least one)
reference_path         [[x, y, z], ...] (at least two points)
instruction            {"instruction_text": str (not empty), "instruction_tokens": [int, ...]}
=====================  ==================================================================

``{split}_gt.json.gz`` maps str(episode_id) to ``{"locations": [[x, y, z], ...],
"actions": [int, ...], "forward_steps": int}``. Coordinates convert to dgnav's floor frame
only through :mod:`dgnav.data.coords`. Every malformed input raises
:class:`dgnav.errors.DatasetError` naming the file, the episode and the field.
"""

from __future__ import annotations

import gzip
import json
import math
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dgnav.data import coords
from dgnav.errors import DatasetError
from dgnav.io import write_json
from dgnav.sim.env import NavTask


@dataclass(frozen=True)
class Goal:
    position: tuple[float, float, float]
    radius: float


@dataclass(frozen=True)
class Instruction:
    instruction_text: str
    instruction_tokens: tuple[int, ...] = ()
    extra: dict = field(default_factory=dict)  # other keys (RxR: language, annotator_id, ...)


@dataclass(frozen=True)
class Episode:
    episode_id: int | str
    trajectory_id: int | str
    scene_id: str
    start_position: tuple[float, float, float]
    start_rotation: tuple[float, float, float, float]
    geodesic_distance: float
    goals: tuple[Goal, ...]
    reference_path: tuple[tuple[float, float, float], ...]
    instruction: Instruction
    info: dict = field(default_factory=dict)  # info keys other than geodesic_distance

    # --- floor-frame views (dgnav.data.coords is the only converter) ---
    @property
    def start_xy(self) -> tuple[float, float]:
        return coords.from_habitat_position(self.start_position)

    @property
    def start_heading_rad(self) -> float:
        return coords.quaternion_to_heading(self.start_rotation)

    @property
    def goal_xy(self) -> tuple[float, float]:
        return coords.from_habitat_position(self.goals[0].position)

    @property
    def reference_path_xy(self) -> np.ndarray:
        return coords.from_habitat_path(self.reference_path)

    @property
    def geodesic_distance_m(self) -> float:
        return self.geodesic_distance

    def to_task(self) -> NavTask:
        return NavTask(self.scene_id, self.start_xy, self.start_heading_rad, self.goal_xy,
                       episode_id=str(self.episode_id))

    def to_dict(self) -> dict[str, Any]:
        return {
            "episode_id": self.episode_id,
            "trajectory_id": self.trajectory_id,
            "scene_id": self.scene_id,
            "start_position": list(self.start_position),
            "start_rotation": list(self.start_rotation),
            "info": {"geodesic_distance": self.geodesic_distance, **self.info},
            "goals": [{"position": list(g.position), "radius": g.radius} for g in self.goals],
            "reference_path": [list(p) for p in self.reference_path],
            "instruction": {"instruction_text": self.instruction.instruction_text,
                            "instruction_tokens": list(self.instruction.instruction_tokens),
                            **self.instruction.extra},
        }


# --- reading ---------------------------------------------------------------------------

def _read_json(path: Path):
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise DatasetError(f"{path}: cannot read file: {exc}") from exc
    if path.suffix == ".gz":
        try:
            raw = gzip.decompress(raw)
        except gzip.BadGzipFile as exc:
            raise DatasetError(f"{path}: not a gzip file ({exc})") from exc
        except (EOFError, zlib.error) as exc:
            raise DatasetError(f"{path}: truncated or corrupt gzip data ({exc})") from exc
    try:
        return json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise DatasetError(f"{path}: not UTF-8 text ({exc})") from exc
    except json.JSONDecodeError as exc:
        raise DatasetError(f"{path}: not valid JSON ({exc})") from exc


class _Checker:
    """Field checks that raise DatasetError naming file, episode and field."""

    def __init__(self, path: Path, episode_id="?"):
        self.path, self.episode_id = path, episode_id

    def fail(self, field_name: str, problem: str):
        where = "" if self.episode_id is None else f" episode {self.episode_id!r}:"  # None: a file-level field
        raise DatasetError(f"{self.path}:{where} field '{field_name}': {problem}")

    def get(self, d: Mapping, key: str, prefix: str = ""):
        if not isinstance(d, Mapping):
            self.fail(prefix.rstrip(".") or key, f"expected an object, got {type(d).__name__}")
        if key not in d:
            self.fail(prefix + key, "missing")
        return d[key]

    def number(self, value, name: str, positive: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(name, f"expected a number, got {type(value).__name__} {value!r}")
        if not math.isfinite(value):
            self.fail(name, f"not finite ({value})")
        if positive and value <= 0:
            self.fail(name, f"must be positive, got {value}")
        return float(value)

    def vector(self, value, name: str, n: int) -> tuple[float, ...]:
        if not isinstance(value, (list, tuple)) or len(value) != n:
            self.fail(name, f"expected a list of {n} numbers, got {value!r:.80}")
        return tuple(self.number(v, f"{name}[{i}]") for i, v in enumerate(value))

    def ident(self, value, name: str):
        if isinstance(value, bool) or not isinstance(value, (int, str)) or value == "":
            self.fail(name, f"expected an int or a non-empty string, got {value!r}")
        return value


def _parse_episode(d, path: Path, index: int) -> Episode:
    c = _Checker(path, episode_id=f"#{index}")
    if not isinstance(d, Mapping):
        c.fail("episodes", f"entry {index} is {type(d).__name__}, not an object")
    c.episode_id = c.ident(c.get(d, "episode_id"), "episode_id")
    trajectory_id = c.ident(c.get(d, "trajectory_id"), "trajectory_id")
    scene_id = c.get(d, "scene_id")
    if not isinstance(scene_id, str) or not scene_id:
        c.fail("scene_id", f"expected a non-empty string, got {scene_id!r}")
    start = c.vector(c.get(d, "start_position"), "start_position", 3)
    rotation = c.vector(c.get(d, "start_rotation"), "start_rotation", 4)
    norm = math.sqrt(sum(v * v for v in rotation))
    if abs(norm - 1.0) > 1e-3:
        c.fail("start_rotation", f"quaternion [x, y, z, w] must have unit norm, has {norm:.4f}")
    info = c.get(d, "info")
    geodesic = c.number(c.get(info, "geodesic_distance", "info."), "info.geodesic_distance", positive=True)
    goals_raw = c.get(d, "goals")
    if not isinstance(goals_raw, list) or not goals_raw:
        c.fail("goals", "expected a non-empty list")
    goals = tuple(Goal(c.vector(c.get(g, "position", f"goals[{k}]."), f"goals[{k}].position", 3),
                       c.number(c.get(g, "radius", f"goals[{k}]."), f"goals[{k}].radius", positive=True))
                  for k, g in enumerate(goals_raw))
    path_raw = c.get(d, "reference_path")
    if not isinstance(path_raw, list) or len(path_raw) < 2:
        c.fail("reference_path", "expected a list of at least two [x, y, z] points")
    reference = tuple(c.vector(p, f"reference_path[{k}]", 3) for k, p in enumerate(path_raw))
    instr = c.get(d, "instruction")
    text = c.get(instr, "instruction_text", "instruction.")
    if not isinstance(text, str) or not text.strip():
        c.fail("instruction.instruction_text", "empty or not a string")
    tokens = instr.get("instruction_tokens", [])
    if not isinstance(tokens, list) or any(isinstance(t, bool) or not isinstance(t, int) for t in tokens):
        c.fail("instruction.instruction_tokens", "expected a list of ints")
    extra_instr = {k: v for k, v in instr.items() if k not in ("instruction_text", "instruction_tokens")}
    extra_info = {k: v for k, v in info.items() if k != "geodesic_distance"}
    return Episode(c.episode_id, trajectory_id, scene_id, start, rotation, geodesic, goals, reference,
                   Instruction(text, tuple(tokens), extra_instr), extra_info)


def load_dataset(path: str | Path, scenes: Mapping | None = None) -> tuple[list[Episode], dict | None]:
    """Episodes and the ``instruction_vocab`` (or None) of a VLN-CE ``{split}.json.gz``.

    With ``scenes`` (scene_id -> :class:`~dgnav.sim.navmesh.NavMesh`), also checks that every
    scene_id is known and that start and goal are navigable and reachable from each other.
    """
    path = Path(path)
    data = _read_json(path)
    c = _Checker(path, episode_id=None)
    if not isinstance(data, Mapping):
        raise DatasetError(f"{path}: top level must be an object with 'episodes', got {type(data).__name__}")
    if "episodes" not in data or not isinstance(data["episodes"], list):
        raise DatasetError(f"{path}: field 'episodes': missing or not a list")
    vocab = data.get("instruction_vocab")
    if vocab is not None and not isinstance(vocab, Mapping):
        c.fail("instruction_vocab", "expected an object")
    episodes, seen = [], set()
    for index, raw in enumerate(data["episodes"]):
        ep = _parse_episode(raw, path, index)
        if str(ep.episode_id) in seen:  # everything downstream keys episodes on str(episode_id)
            _Checker(path, ep.episode_id).fail("episode_id", "duplicate episode_id in this file (as a string)")
        seen.add(str(ep.episode_id))
        episodes.append(ep)
    if scenes is not None:
        for ep in episodes:
            check_episode_in_scene(ep, scenes, path)
    return episodes, vocab


def load_episodes(path: str | Path, scenes: Mapping | None = None) -> list[Episode]:
    """The episodes of a VLN-CE ``{split}.json.gz`` (see :func:`load_dataset`)."""
    return load_dataset(path, scenes)[0]


def check_episode_in_scene(ep: Episode, scenes: Mapping, path: str | Path = "<memory>") -> None:
    """Raise DatasetError unless ep's scene is known and its start and goal are navigable and
    mutually reachable."""
    c = _Checker(Path(path), ep.episode_id)
    if ep.scene_id not in scenes:
        c.fail("scene_id", f"unknown scene {ep.scene_id!r}")
    nav = scenes[ep.scene_id]
    if not nav.is_navigable(ep.start_xy):
        c.fail("start_position", f"{list(ep.start_position)} is not navigable in {ep.scene_id}")
    if not nav.is_navigable(ep.goal_xy):
        c.fail("goals[0].position", f"{list(ep.goals[0].position)} is not navigable in {ep.scene_id}")
    if nav.component_of(ep.start_xy) != nav.component_of(ep.goal_xy):
        c.fail("goals[0].position", f"unreachable from the start in {ep.scene_id}")


def load_gt(path: str | Path) -> dict[str, dict]:
    """The ``{split}_gt.json.gz`` map: str(episode_id) -> {locations, actions, forward_steps}."""
    path = Path(path)
    data = _read_json(path)
    if not isinstance(data, Mapping):
        raise DatasetError(f"{path}: top level must be an object keyed by episode_id")
    for eid, entry in data.items():
        c = _Checker(path, eid)
        locations = c.get(entry, "locations")
        if not isinstance(locations, list) or not locations:
            c.fail("locations", "expected a non-empty list of [x, y, z]")
        for k, p in enumerate(locations):
            c.vector(p, f"locations[{k}]", 3)
        actions = c.get(entry, "actions")
        if not isinstance(actions, list) or any(not isinstance(a, int) or isinstance(a, bool) or a not in (0, 1, 2, 3)
                                                for a in actions):
            c.fail("actions", "expected a list of integer actions 0..3")
        steps = entry.get("forward_steps", 0)
        if not isinstance(steps, int) or isinstance(steps, bool) or steps < 0:
            c.fail("forward_steps", f"expected an integer >= 0, got {steps!r}")
    return dict(data)


# --- writing ---------------------------------------------------------------------------

def save_episodes(path: str | Path, episodes, vocab: dict | None = None) -> None:
    """Write episodes (and the vocabulary) as canonical gzipped JSON, atomically.

    The same episodes give byte-identical files.
    """
    ids = [str(ep.episode_id) for ep in episodes]
    if len(set(ids)) != len(ids):
        raise DatasetError(f"{path}: duplicate episode_id among the episodes to save")
    data = {"episodes": [ep.to_dict() for ep in episodes]}
    if vocab is not None:
        data["instruction_vocab"] = vocab
    write_json(path, data)


def save_gt(path: str | Path, gt: Mapping[str, dict]) -> None:
    write_json(path, {str(k): v for k, v in gt.items()})


def episodes_by_path(episodes) -> dict[str, list[Episode]]:
    """str(trajectory_id) -> its episodes, in the given order (paths in order of first appearance).
    R2R paths carry several instructions; a teacher, which ignores them, needs one per path."""
    out: dict[str, list[Episode]] = {}
    for e in episodes:
        out.setdefault(str(e.trajectory_id), []).append(e)
    return out
