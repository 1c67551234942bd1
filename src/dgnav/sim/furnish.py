"""Placing furniture and landmarks (:mod:`dgnav.sim.furniture`) room by room.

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
from dgnav.sim.furniture import CATEGORY_SPECS, ROOM_PLANS
from dgnav.sim.occupancy import Grid, erode, label_components, object_aabb
from dgnav.sim.scene_spec import Door, Part, Rect, Room, SceneObject, SceneSpec


@dataclass(frozen=True)
class FurnishConfig:
    """Furnishing parameters (lengths in metres)."""

    agent_radius_m: float = 0.1
    follow_margin_m: float = 0.1  # rooms stay connected for a radius this much larger, too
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
        """True if the room stays one navigable component reaching every door, both for the
        agent's radius and for the radius plus ``follow_margin_m``."""
        free = self.free.copy()
        occupied = np.zeros_like(free)
        for o in self.objects + [obj]:
            self.grid.fill_object(occupied, o)
        free &= ~occupied
        i, j = self.grid.cell_of(np.array([d.center for d in self.doors]).reshape(-1, 2))
        for radius in (self.cfg.agent_radius_m, self.cfg.agent_radius_m + self.cfg.follow_margin_m):
            navigable = erode(free, self.cfg.cell_m, radius)  # no pockets, and comfortable passages
            if label_components(navigable)[1] != 1 or not np.all(navigable[i, j]):
                return False
        return True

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
