"""Furniture and landmarks: category-specific shapes and colours, placed room by room.

Each category has a builder that returns primitive parts in the object frame (width along
local x, back at local -y, front facing +y) and a placement rule: "wall" objects stand with
their back against a wall, "free" objects stand inside the room. Every part of an object is
an obstacle for the agent (its footprint is what the navmesh rasterises), so every object
has a low part covering its whole footprint.

A proposal is kept only if it stays inside the room, clear of other objects and of the
approach zone of every door, and the room's navigable space stays one connected component
that reaches every door (checked on a local occupancy grid).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from dgnav.errors import ConfigError
from dgnav.sim import semantics
from dgnav.sim.occupancy import Grid, erode, label_components, object_aabb
from dgnav.sim.scene_spec import Door, Part, Rect, Room, SceneObject, SceneSpec


@dataclass(frozen=True)
class FurnishConfig:
    """Furnishing parameters (lengths in metres)."""

    agent_radius_m: float = 0.1
    cell_m: float = 0.05
    door_zone_depth_m: float = 1.0
    object_gap_m: float = 0.05
    objects_per_m2: float = 0.12
    max_optional_objects: int = 5
    tries_per_object: int = 12
    corridor_objects_max: int = 3

    def __post_init__(self):
        for name in ("agent_radius_m", "cell_m", "door_zone_depth_m", "objects_per_m2"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"FurnishConfig.{name} must be positive, got {getattr(self, name)}")
        if self.tries_per_object < 1 or self.max_optional_objects < 0:
            raise ConfigError("FurnishConfig.tries_per_object must be >= 1 and "
                              "max_optional_objects >= 0")


# --- shapes ----------------------------------------------------------------------------

def _box(cx, cy, z0, hx, hy, height, rgb) -> Part:
    return Part("box", (cx, cy, z0 + height / 2), (hx, hy, height / 2), rgb)


def _cyl(cx, cy, z0, radius, height, rgb) -> Part:
    return Part("cylinder", (cx, cy, z0 + height / 2), (radius, radius, height / 2), rgb)


def _shade(rgb, factor):
    return tuple(round(v * factor, 3) for v in rgb)


def _sofa(rng, rgb, scale=1.0):
    w, d = rng.uniform(1.6, 2.2) * scale, rng.uniform(0.8, 0.95)
    hx, hy = w / 2, d / 2
    return [_box(0, 0, 0, hx, hy, 0.42, rgb),
            _box(0, -hy + 0.1, 0.42, hx, 0.1, 0.45, _shade(rgb, 0.85)),
            _box(-hx + 0.08, 0.05, 0.42, 0.08, hy - 0.05, 0.2, _shade(rgb, 0.9)),
            _box(hx - 0.08, 0.05, 0.42, 0.08, hy - 0.05, 0.2, _shade(rgb, 0.9))]


def _table(rng, rgb, small=False):
    w, d = (rng.uniform(0.9, 1.2), rng.uniform(0.5, 0.7)) if small else (
        rng.uniform(1.2, 1.8), rng.uniform(0.8, 1.0))
    h = 0.45 if small else 0.75
    hx, hy = w / 2, d / 2
    legs = [_box(sx * (hx - 0.05), sy * (hy - 0.05), 0, 0.03, 0.03, h - 0.04, _shade(rgb, 0.8))
            for sx in (-1, 1) for sy in (-1, 1)]
    return [_box(0, 0, h - 0.04, hx, hy, 0.04, rgb)] + legs


def _chair(rng, rgb):
    s = rng.uniform(0.21, 0.25)
    legs = [_box(sx * (s - 0.03), sy * (s - 0.03), 0, 0.02, 0.02, 0.43, _shade(rgb, 0.7))
            for sx in (-1, 1) for sy in (-1, 1)]
    return [_box(0, 0, 0.43, s, s, 0.05, rgb), _box(0, -s + 0.025, 0.48, s, 0.025, 0.45, rgb)] + legs


def _bed(rng, rgb):
    w, length = rng.uniform(1.4, 1.8), rng.uniform(1.95, 2.1)
    hx, hy = w / 2, length / 2
    wood = semantics.COLORS["brown"]
    return [_box(0, 0, 0, hx, hy, 0.3, wood),
            _box(0, 0.05, 0.3, hx - 0.03, hy - 0.08, 0.22, rgb),
            _box(0, -hy + 0.04, 0, hx, 0.04, 1.0, _shade(wood, 0.8)),
            _box(0, -hy + 0.3, 0.52, hx - 0.15, 0.15, 0.1, semantics.COLORS["white"])]


def _plant(rng, rgb):
    r = rng.uniform(0.16, 0.24)
    leaves = (0.18, rng.uniform(0.45, 0.6), 0.2)
    return [_cyl(0, 0, 0, r, 0.4, rgb),
            Part("sphere", (0, 0, 0.4 + r * 1.6), (r * 1.6, r * 1.6, r * 1.6), leaves)]


def _cabinet(rng, rgb):
    w, d, h = rng.uniform(0.8, 1.4), rng.uniform(0.45, 0.6), rng.uniform(0.9, 1.9)
    return [_box(0, 0, 0, w / 2, d / 2, h, rgb),
            _box(0, d / 2 - 0.01, 0.05, w / 2 - 0.04, 0.012, h - 0.1, _shade(rgb, 0.85))]


def _tv(rng, rgb):
    w = rng.uniform(1.2, 1.6)
    screen = rng.uniform(0.9, w - 0.1)
    return [_box(0, 0, 0, w / 2, 0.2, 0.5, rgb),
            _box(0, -0.05, 0.5, screen / 2, 0.03, screen * 0.56, semantics.COLORS["black"])]


def _lamp(rng, rgb):
    h = rng.uniform(1.3, 1.6)
    metal = semantics.COLORS["grey"]
    return [_cyl(0, 0, 0, 0.16, 0.04, metal), _cyl(0, 0, 0.04, 0.02, h - 0.04, metal),
            _cyl(0, 0, h - 0.05, 0.16, 0.3, rgb)]


def _shelf(rng, rgb):
    w, d, h = rng.uniform(0.8, 1.6), 0.35, rng.uniform(1.6, 2.0)
    hx, hy = w / 2, d / 2
    parts = [_box(0, 0, 0, hx, hy, 0.08, rgb), _box(0, -hy + 0.01, 0.08, hx, 0.01, h - 0.08, rgb),
             _box(-hx + 0.02, 0, 0.08, 0.02, hy, h - 0.08, rgb),
             _box(hx - 0.02, 0, 0.08, 0.02, hy, h - 0.08, rgb)]
    board = _shade(rgb, 0.85)
    parts += [_box(0, 0, z, hx - 0.04, hy, 0.025, board) for z in np.linspace(0.5, h - 0.05, 3)]
    return parts


def _barrier(rng, rgb):
    w = rng.uniform(1.0, 1.5)
    hx = w / 2
    white = semantics.COLORS["white"]
    return [_box(0, 0, 0, hx, 0.12, 0.05, semantics.COLORS["grey"]),
            _box(-hx + 0.03, 0, 0.05, 0.03, 0.03, 0.95, white),
            _box(hx - 0.03, 0, 0.05, 0.03, 0.03, 0.95, white),
            _box(0, 0, 0.55, hx, 0.03, 0.35, rgb)]


def _fridge(rng, rgb):
    w, h = rng.uniform(0.6, 0.8), rng.uniform(1.7, 1.9)
    return [_box(0, 0, 0, w / 2, 0.35, h, rgb),
            _box(w / 2 - 0.08, 0.36, h * 0.45, 0.02, 0.02, 0.4, semantics.COLORS["grey"])]


def _bathtub(rng, rgb):
    length, d = rng.uniform(1.5, 1.8), rng.uniform(0.7, 0.8)
    return [_box(0, 0, 0, length / 2, d / 2, 0.55, rgb),
            _box(0, 0, 0.5, length / 2 - 0.08, d / 2 - 0.08, 0.06, _shade(rgb, 0.75))]


def _toilet(rng, rgb):
    return [_box(0, 0.05, 0, 0.19, 0.25, 0.4, rgb), _box(0, -0.22, 0.4, 0.2, 0.08, 0.4, rgb)]


def _sink(rng, rgb):
    w = rng.uniform(0.5, 0.8)
    return [_box(0, 0, 0, w / 2, 0.25, 0.82, rgb),
            _box(0, 0.02, 0.82, w / 2 - 0.05, 0.18, 0.06, semantics.COLORS["white"])]


def _desk(rng, rgb):
    w, d = rng.uniform(1.2, 1.6), rng.uniform(0.6, 0.75)
    hx, hy = w / 2, d / 2
    return [_box(0, 0, 0.71, hx, hy, 0.04, rgb),
            _box(-hx + 0.02, 0, 0, 0.02, hy, 0.71, _shade(rgb, 0.8)),
            _box(hx - 0.02, 0, 0, 0.02, hy, 0.71, _shade(rgb, 0.8)),
            _box(0, 0, 0, hx, hy, 0.02, _shade(rgb, 0.8))]


def _counter(rng, rgb):
    w = rng.uniform(1.6, 2.8)
    return [_box(0, 0, 0, w / 2, 0.3, 0.88, rgb),
            _box(0, 0.01, 0.88, w / 2, 0.31, 0.04, semantics.COLORS["grey"])]


def _pillar(rng, rgb):
    return [_cyl(0, 0, 0, rng.uniform(0.18, 0.28), 2.6, rgb)]


@dataclass(frozen=True)
class CategorySpec:
    build: object  # (rng, rgb) -> list[Part]
    placement: str  # "wall" or "free"
    colors: tuple[str, ...]


CATEGORY_SPECS = {
    "sofa": CategorySpec(_sofa, "wall", ("red", "blue", "grey", "green", "brown", "yellow")),
    "armchair": CategorySpec(lambda rng, rgb: _sofa(rng, rgb, 0.45), "free",
                             ("red", "blue", "grey", "green", "brown", "yellow")),
    "table": CategorySpec(_table, "free", ("brown", "white", "black")),
    "chair": CategorySpec(_chair, "free", ("brown", "black", "white", "red", "blue")),
    "bed": CategorySpec(_bed, "wall", ("blue", "white", "green", "red", "purple", "pink", "grey")),
    "plant": CategorySpec(_plant, "free", ("white", "black", "orange", "blue", "red")),
    "cabinet": CategorySpec(_cabinet, "wall", ("white", "brown", "grey", "black")),
    "tv": CategorySpec(_tv, "wall", ("black", "white", "brown", "grey")),
    "lamp": CategorySpec(_lamp, "free", ("white", "yellow", "red", "orange", "blue")),
    "shelf": CategorySpec(_shelf, "wall", ("brown", "white", "black")),
    "barrier": CategorySpec(_barrier, "free", ("red", "yellow", "orange", "blue")),
    "fridge": CategorySpec(_fridge, "wall", ("white", "grey", "black", "red")),
    "bathtub": CategorySpec(_bathtub, "wall", ("white", "blue", "pink")),
    "toilet": CategorySpec(_toilet, "wall", ("white", "black", "blue")),
    "sink": CategorySpec(_sink, "wall", ("white", "grey", "blue")),
    "desk": CategorySpec(_desk, "wall", ("brown", "white", "black", "grey")),
    "counter": CategorySpec(_counter, "wall", ("white", "grey", "black", "green", "blue")),
    "pillar": CategorySpec(_pillar, "free", ("white", "grey", "red")),
}
assert set(CATEGORY_SPECS) == set(semantics.OBJECT_CATEGORIES)

# Required categories, then optional ones, per room type.
ROOM_PLANS = {
    "living room": (("sofa", "tv"), ("table", "armchair", "plant", "lamp", "shelf", "cabinet")),
    "kitchen": (("counter", "fridge"), ("table", "plant", "cabinet", "sink")),
    "bedroom": (("bed",), ("cabinet", "lamp", "plant", "desk", "shelf", "armchair")),
    "bathroom": (("toilet", "sink"), ("bathtub", "cabinet", "plant")),
    "office": (("desk",), ("shelf", "cabinet", "plant", "lamp", "armchair")),
    "dining room": (("table",), ("cabinet", "plant", "lamp", "shelf")),
    "hall": (("pillar",), ("plant", "sofa", "barrier", "lamp", "armchair", "pillar")),
    "hallway": ((), ("plant", "lamp", "cabinet")),
}


# --- placement -------------------------------------------------------------------------

class _RoomFurnisher:
    def __init__(self, spec: SceneSpec, room: Room, cfg: FurnishConfig):
        self.cfg, self.room = cfg, room
        t = spec.wall_thickness_m
        r = room.rect
        self.interior = Rect(r.x0 + t / 2, r.y0 + t / 2, r.x1 - t / 2, r.y1 - t / 2)
        self.placement_area = self.interior
        self.doors = [d for d in spec.doors if room.room_id in d.rooms]
        if room.room_type == "hallway":  # keep corridor ends (junctions) clear
            short = min(r.width_m, r.depth_m)
            ex, ey = (short, 0.0) if r.width_m > r.depth_m else (0.0, short)
            i = self.interior
            ok = i.x1 - i.x0 > 2 * ex + 0.5 and i.y1 - i.y0 > 2 * ey + 0.5
            self.placement_area = Rect(i.x0 + ex, i.y0 + ey, i.x1 - ex, i.y1 - ey) if ok else None
            self.doors = [d for d in spec.doors if r.contains(d.center, margin_m=t)]
        self.door_zones = [self._door_zone(d, cfg.door_zone_depth_m) for d in self.doors]
        self.objects: list[SceneObject] = []
        window = Rect(r.x0 - 0.4, r.y0 - 0.4, r.x1 + 0.4, r.y1 + 0.4)
        self.grid = Grid.covering(window, cfg.cell_m)
        self.free = np.zeros(self.grid.shape, bool)
        self.grid.fill_rect(self.free, self.interior)
        for d in self.doors:
            self.grid.fill_rect(self.free, self._door_zone(d, 0.4, both_sides=True))

    def _door_zone(self, door: Door, depth: float, both_sides: bool = False) -> Rect:
        """The door gap extended ``depth`` into the room (or both ways), widened unless both."""
        cx, cy = door.center
        half = door.width_m / 2 + (0.0 if both_sides else 0.15)
        if door.axis == "x":
            lo = cy - depth if both_sides or cy > self.room.rect.center[1] else cy
            return Rect(cx - half, lo, cx + half, lo + (2 * depth if both_sides else depth))
        lo = cx - depth if both_sides or cx > self.room.rect.center[0] else cx
        return Rect(lo, cy - half, lo + (2 * depth if both_sides else depth), cy + half)

    def fits(self, obj: SceneObject, exempt: SceneObject | None = None) -> bool:
        box = object_aabb(obj)
        i = self.placement_area
        if box.x0 < i.x0 - 1e-6 or box.y0 < i.y0 - 1e-6 or box.x1 > i.x1 + 1e-6 or box.y1 > i.y1 + 1e-6:
            return False
        gap = self.cfg.object_gap_m
        for other in self.objects:
            if other is exempt:
                continue
            o = object_aabb(other)
            if box.x0 < o.x1 + gap and o.x0 < box.x1 + gap and box.y0 < o.y1 + gap and o.y0 < box.y1 + gap:
                return False
        return not any(box.x0 < z.x1 and z.x0 < box.x1 and box.y0 < z.y1 and z.y0 < box.y1
                       for z in self.door_zones)

    def connected_with(self, obj: SceneObject) -> bool:
        """True if the room stays one navigable component reaching every door."""
        free = self.free.copy()
        occupied = np.zeros_like(free)
        for o in self.objects + [obj]:
            self.grid.fill_object(occupied, o)
        navigable = erode(free & ~occupied, self.cfg.cell_m, self.cfg.agent_radius_m)
        labels, n = label_components(navigable)
        if n != 1:
            return False
        i, j = self.grid.cell_of(np.array([d.center for d in self.doors]).reshape(-1, 2))
        return bool(np.all(navigable[i, j]))

    def try_add(self, obj: SceneObject, exempt=None) -> bool:
        if self.fits(obj, exempt) and self.connected_with(obj):
            self.objects.append(obj)
            return True
        return False


def _make(rng, category: str, object_id: int, room_id: int, xy, yaw_rad, **kw) -> SceneObject:
    """Build an object of ``category`` (random colour and size) at pose (xy, yaw)."""
    spec = CATEGORY_SPECS[category]
    color = spec.colors[int(rng.integers(len(spec.colors)))]
    base = semantics.COLORS[color]
    rgb = tuple(round(float(np.clip(v + rng.uniform(-0.04, 0.04), 0, 1)), 3) for v in base)
    parts = tuple(Part(p.shape, tuple(round(float(v), 4) for v in p.center),
                       tuple(round(float(v), 4) for v in p.half_extents), p.rgb)
                  for p in spec.build(rng, rgb, **kw))
    return SceneObject(object_id, category, color, (round(float(xy[0]), 3), round(float(xy[1]), 3)),
                       round(float(yaw_rad), 6), room_id, parts)


def _propose(rng, category: str, furnisher: _RoomFurnisher, object_id: int, **kw) -> SceneObject:
    """A candidate pose for ``category`` in the room (not yet checked)."""
    inner = furnisher.placement_area
    if CATEGORY_SPECS[category].placement == "wall":
        side = int(rng.integers(4))  # the wall it backs onto: bottom, top, left, right
        yaw = (0.0, math.pi, -math.pi / 2, math.pi / 2)[side]  # local +y -> into the room
    else:
        side, yaw = None, float(rng.integers(4)) * math.pi / 2
    obj = _make(rng, category, object_id, furnisher.room.room_id, (0.0, 0.0), yaw, **kw)
    box = object_aabb(obj)  # footprint relative to the object's origin

    def along(lo, hi):
        return rng.uniform(lo, hi) if hi > lo else 0.5 * (lo + hi)

    x = along(inner.x0 - box.x0, inner.x1 - box.x1)
    y = along(inner.y0 - box.y0, inner.y1 - box.y1)
    gap = 0.005
    if side == 0:
        y = inner.y0 - box.y0 + gap
    elif side == 1:
        y = inner.y1 - box.y1 - gap
    elif side == 2:
        x = inner.x0 - box.x0 + gap
    elif side == 3:
        x = inner.x1 - box.x1 - gap
    return replace(obj, position=(round(float(x), 3), round(float(y), 3)))


def _chairs_around(rng, table: SceneObject, furnisher: _RoomFurnisher, next_id: int):
    """Up to six chairs facing the table's long sides and ends."""
    box = object_aabb(table)
    cx, cy = table.position
    seats = []
    for along in (-0.35, 0.35):
        seats += [((cx + along * box.width_m / 1.4, box.y1 + 0.3), math.pi),
                  ((cx + along * box.width_m / 1.4, box.y0 - 0.3), 0.0)]
    seats += [((box.x1 + 0.3, cy), math.pi / 2), ((box.x0 - 0.3, cy), -math.pi / 2)]
    color_rng = np.random.default_rng(rng.integers(1 << 31))
    chairs = []
    for k in rng.permutation(len(seats))[: int(rng.integers(2, 7))]:
        xy, yaw = seats[k]
        # A chair at yaw faces local +y rotated by yaw; seats face the table.
        chair = _make(color_rng, "chair", next_id + len(chairs), table.room_id, xy, yaw)
        if furnisher.try_add(chair, exempt=table):
            chairs.append(chair)
    return chairs


def furnish(spec: SceneSpec, rng, cfg: FurnishConfig) -> SceneSpec:
    """Return ``spec`` with objects placed in every room (deterministic given ``rng``)."""
    objects: list[SceneObject] = []
    corridor_budget = int(rng.integers(cfg.corridor_objects_max + 1))
    for room in spec.rooms:
        required, optional = ROOM_PLANS[room.room_type]
        if room.room_type == "hallway":
            n_optional = 1 if corridor_budget > 0 and rng.random() < 0.5 else 0
            corridor_budget -= n_optional
        else:
            n_optional = int(min(cfg.max_optional_objects,
                                 rng.poisson(cfg.objects_per_m2 * room.rect.area_m2)))
        plan = list(required) + [optional[k] for k in rng.integers(len(optional), size=n_optional)]
        furnisher = _RoomFurnisher(spec, room, cfg)
        if furnisher.placement_area is None:
            continue
        for category in plan:
            kw = {"small": True} if category == "table" and room.room_type == "living room" else {}
            for _ in range(cfg.tries_per_object):
                obj = _propose(rng, category, furnisher, len(objects) + len(furnisher.objects), **kw)
                if furnisher.try_add(obj):
                    if category == "table" and room.room_type in ("dining room", "kitchen"):
                        _chairs_around(rng, obj, furnisher, len(objects) + len(furnisher.objects))
                    break
        objects += furnisher.objects
    return replace(spec, objects=tuple(objects))
