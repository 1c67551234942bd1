"""Furniture and landmark categories: primitive-part shapes, colours, placement rules.

Each builder returns parts in the object frame: width along local x, back at local -y,
front facing +y, z up from the floor. "wall" objects stand with their back against a wall,
"free" objects stand inside the room. Every part is an obstacle for the agent (its footprint
is what the navmesh rasterises), so every object has a low part covering its footprint.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dgnav.sim import semantics
from dgnav.sim.scene_spec import Part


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
