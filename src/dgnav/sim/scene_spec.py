"""SceneSpec: the complete, JSON-serialisable description of one generated house.

Everything the world, the navigable-space builder and the instruction generator need is
here; nothing is re-derived from the random seed later. Positions are metres in the floor
plane (x, y), heights z up (see :mod:`dgnav.sim.conventions`).

``SceneSpec.from_json(spec.to_json()) == spec`` and the JSON text is byte-identical for
equal specs (sorted keys, fixed separators, floats written by ``repr``).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, fields
from typing import Any

from dgnav.errors import SceneError
from dgnav.sim.semantics import OBJECT_CATEGORIES, ROOM_TYPES

RGB = tuple[float, float, float]
XY = tuple[float, float]


@dataclass(frozen=True)
class Rect:
    """Axis-aligned rectangle ``[x0, x1] x [y0, y1]`` in metres."""

    x0: float
    y0: float
    x1: float
    y1: float

    def __post_init__(self):
        for name in ("x0", "y0", "x1", "y1"):  # ints become floats: equal specs, equal JSON
            object.__setattr__(self, name, float(getattr(self, name)))
        if not (self.x1 > self.x0 and self.y1 > self.y0):
            raise SceneError(f"Rect needs x1 > x0 and y1 > y0, got {self}")

    @property
    def width_m(self) -> float:
        return self.x1 - self.x0

    @property
    def depth_m(self) -> float:
        return self.y1 - self.y0

    @property
    def area_m2(self) -> float:
        return self.width_m * self.depth_m

    @property
    def center(self) -> XY:
        return (0.5 * (self.x0 + self.x1), 0.5 * (self.y0 + self.y1))

    def contains(self, xy, margin_m: float = 0.0) -> bool:
        x, y = xy
        return (self.x0 - margin_m <= x <= self.x1 + margin_m) and (
            self.y0 - margin_m <= y <= self.y1 + margin_m
        )


@dataclass(frozen=True)
class Room:
    """A room or a corridor piece (room_type "hallway"); corridor pieces may overlap."""

    room_id: int
    room_type: str
    rect: Rect
    floor_rgb: RGB
    wall_rgb: RGB

    def __post_init__(self):
        if self.room_type not in ROOM_TYPES:
            raise SceneError(f"Room {self.room_id}: unknown room type {self.room_type!r}")


@dataclass(frozen=True)
class WallSlab:
    """A vertical box from ``z0_m`` to ``z1_m`` over footprint ``rect``.

    Walls are two slabs thick, one per side, each painted in the colour of the room it faces
    (``room_id``; -1 for faces no room sees). Lintels above doors are slabs of category
    "door frame".
    """

    rect: Rect
    z0_m: float
    z1_m: float
    rgb: RGB
    room_id: int
    category: str = "wall"


@dataclass(frozen=True)
class Door:
    """An opening in a wall between two regions.

    ``axis`` is the direction the wall runs ("x" or "y"); the door is crossed moving along
    the other axis. ``kind`` is "door" (about 1 m, with a lintel) or "opening" (wide, open
    plan, no lintel). ``rooms`` are the two room ids it joins.
    """

    door_id: int
    center: XY
    width_m: float
    axis: str
    rooms: tuple[int, int]
    kind: str = "door"

    def __post_init__(self):
        if self.axis not in ("x", "y") or self.kind not in ("door", "opening"):
            raise SceneError(f"Door {self.door_id}: axis must be x/y and kind door/opening, "
                             f"got {self.axis!r}, {self.kind!r}")


@dataclass(frozen=True)
class Part:
    """A primitive of an object, in the object's frame (before its yaw and position).

    shape "box": ``half_extents`` = (hx, hy, hz); "cylinder": (radius, radius, half height);
    "sphere": (radius, radius, radius). ``center`` is (x, y, z) with z above the floor.
    """

    shape: str
    center: tuple[float, float, float]
    half_extents: tuple[float, float, float]
    rgb: RGB

    def __post_init__(self):
        if self.shape not in ("box", "cylinder", "sphere"):
            raise SceneError(f"Part.shape must be box, cylinder or sphere, got {self.shape!r}")
        if min(self.half_extents) <= 0:
            raise SceneError(f"Part.half_extents must be positive, got {self.half_extents}")


@dataclass(frozen=True)
class SceneObject:
    """A furniture or landmark object made of primitive parts."""

    object_id: int
    category: str
    color: str
    position: XY
    yaw_rad: float
    room_id: int
    parts: tuple[Part, ...]

    def __post_init__(self):
        if self.category not in OBJECT_CATEGORIES:
            raise SceneError(f"SceneObject {self.object_id}: unknown category {self.category!r}")
        if not self.parts:
            raise SceneError(f"SceneObject {self.object_id}: needs at least one part")

    def world_parts(self) -> list[tuple[Part, tuple[float, float, float]]]:
        """Each part with its centre in world coordinates (the part keeps its local axes)."""
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        out = []
        for part in self.parts:
            lx, ly, lz = part.center
            world = (self.position[0] + c * lx - s * ly, self.position[1] + s * lx + c * ly, lz)
            out.append((part, world))
        return out


@dataclass(frozen=True)
class Junction:
    """A corridor junction: "L" (corner), "T" (three ways) or "X" (crossing)."""

    position: XY
    kind: str


@dataclass(frozen=True)
class SceneSpec:
    """One procedurally generated single-floor house."""

    scene_id: str
    seed: int
    attempt: int
    generator_version: int
    width_m: float
    depth_m: float
    wall_height_m: float
    wall_thickness_m: float
    rooms: tuple[Room, ...]
    walls: tuple[WallSlab, ...]
    doors: tuple[Door, ...]
    objects: tuple[SceneObject, ...]
    junctions: tuple[Junction, ...]

    def __post_init__(self):
        if not isinstance(self.scene_id, str) or not all(
                isinstance(v, int) and not isinstance(v, bool) for v in (self.seed, self.attempt)):
            raise SceneError("SceneSpec needs a str scene_id and int seed / attempt")
        for name in ("width_m", "depth_m", "wall_height_m", "wall_thickness_m"):
            object.__setattr__(self, name, float(getattr(self, name)))
            if not getattr(self, name) > 0:
                raise SceneError(f"SceneSpec {self.scene_id}: {name} must be positive")

    @property
    def bounds(self) -> Rect:
        return Rect(0.0, 0.0, self.width_m, self.depth_m)

    def room(self, room_id: int) -> Room:
        for room in self.rooms:
            if room.room_id == room_id:
                return room
        raise SceneError(f"scene {self.scene_id}: no room with id {room_id}")

    def room_at(self, xy) -> Room | None:
        """The room containing point ``xy`` (rooms before corridor pieces), or None."""
        return find_room(self.rooms, xy)

    def to_json(self) -> str:
        return json.dumps(asdict(self), sort_keys=True, separators=(",", ":"))

    @classmethod
    def from_json(cls, text: str) -> SceneSpec:
        try:
            data = json.loads(text)
            return _build(cls, data)
        except SceneError:
            raise
        except (ValueError, TypeError, KeyError, AttributeError) as exc:
            raise SceneError(f"invalid SceneSpec JSON: {type(exc).__name__}: {exc}") from exc


def find_room(rooms, xy, margin_m: float = 0.0) -> Room | None:
    """The first room (then corridor piece) whose rectangle contains ``xy``.

    ``margin_m`` < 0 requires the point to be that far inside (a strict test on boundaries).
    """
    hit = None
    for room in rooms:
        if room.rect.contains(xy, margin_m):
            if room.room_type != "hallway":
                return room
            hit = hit or room
    return hit


def _as_tuple(value, item=float):
    return tuple(item(v) for v in value)


def _build(cls, data: dict[str, Any]):
    """Rebuild a dataclass tree from ``asdict`` output (lists back to tuples)."""
    builders = {
        Rect: lambda d: Rect(**{k: float(d[k]) for k in ("x0", "y0", "x1", "y1")}),
        Room: lambda d: Room(
            int(d["room_id"]), str(d["room_type"]), _build(Rect, d["rect"]),
            _as_tuple(d["floor_rgb"]), _as_tuple(d["wall_rgb"]),
        ),
        WallSlab: lambda d: WallSlab(
            _build(Rect, d["rect"]), float(d["z0_m"]), float(d["z1_m"]),
            _as_tuple(d["rgb"]), int(d["room_id"]), str(d["category"]),
        ),
        Door: lambda d: Door(
            int(d["door_id"]), _as_tuple(d["center"]), float(d["width_m"]), str(d["axis"]),
            _as_tuple(d["rooms"], int), str(d["kind"]),
        ),
        Part: lambda d: Part(
            str(d["shape"]), _as_tuple(d["center"]), _as_tuple(d["half_extents"]),
            _as_tuple(d["rgb"]),
        ),
        SceneObject: lambda d: SceneObject(
            int(d["object_id"]), str(d["category"]), str(d["color"]), _as_tuple(d["position"]),
            float(d["yaw_rad"]), int(d["room_id"]), tuple(_build(Part, p) for p in d["parts"]),
        ),
        Junction: lambda d: Junction(_as_tuple(d["position"]), str(d["kind"])),
    }
    if cls in builders:
        return builders[cls](data)
    nested = {"rooms": Room, "walls": WallSlab, "doors": Door, "objects": SceneObject,
              "junctions": Junction}
    kwargs = {}
    for f in fields(cls):
        value = data[f.name]
        if f.name in nested:
            kwargs[f.name] = tuple(_build(nested[f.name], v) for v in value)
        else:
            kwargs[f.name] = value
    return cls(**kwargs)
