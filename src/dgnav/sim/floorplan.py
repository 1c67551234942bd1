"""Procedural single-floor houses: corridors, rooms, doors, walls; ``generate_house``.

The layout is built on a coarse lattice of interior lines. A subset of lattice edges becomes
corridors (width ``c``): a random spanning tree over the interior lattice nodes plus extra
edges and stubs to the outer walls, so corridor junctions are L (corner), T and X shaped.
Each lattice cell, shrunk by ``c / 2`` on every side that borders a corridor, is a block that
is either kept whole as an open hall or split (binary space partition) into rooms. Rooms get
types by size, doors follow a random spanning tree over the region adjacency graph (so every
room is reachable), open-plan rooms get wide openings. Walls are two-slab boxes along every
room boundary, each face painted in the colour of the room it faces. Furniture is placed by
:mod:`dgnav.sim.furnish`; corridors live in :mod:`dgnav.sim.corridors`, doors and walls
in :mod:`dgnav.sim.walls`. A house whose navigable space is not one connected component is
rejected and regenerated from ``(seed, attempt + 1)``, deterministically.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from dgnav.errors import ConfigError, SceneError
from dgnav.sim import semantics
from dgnav.sim.corridors import UnionFind, choose_corridors, junctions, lattice_lines, quantise
from dgnav.sim.furnish import FurnishConfig, furnish
from dgnav.sim.scene_spec import Rect, Room, SceneSpec
from dgnav.sim.walls import build_walls, doors_connect, place_doors

GENERATOR_VERSION = 2


@dataclass(frozen=True)
class HouseConfig:
    """Sizes and probabilities of the house generator (lengths in metres)."""

    side_min_m: float = 8.0
    side_max_m: float = 30.0
    corridor_width_min_m: float = 1.3
    corridor_width_max_m: float = 1.8
    line_spacing_min_m: float = 5.0
    line_spacing_max_m: float = 8.0
    min_room_side_m: float = 2.4
    room_area_min_m2: float = 9.0
    room_area_max_m2: float = 30.0
    hall_min_area_m2: float = 28.0
    p_hall: float = 0.35
    p_extra_corridor: float = 0.35
    p_stub: float = 0.3
    p_extra_door: float = 0.2
    p_open_plan: float = 0.4
    door_width_min_m: float = 0.9
    door_width_max_m: float = 1.1
    door_margin_m: float = 0.25
    wall_thickness_m: float = 0.1
    wall_height_m: float = 2.6
    door_height_m: float = 2.1
    max_attempts: int = 20
    furnish: FurnishConfig = FurnishConfig()

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name.startswith("p_") and not 0.0 <= value <= 1.0:
                raise ConfigError(f"HouseConfig.{f.name} must be in [0, 1], got {value}")
            if f.name.endswith(("_m", "_m2")) and value <= 0:
                raise ConfigError(f"HouseConfig.{f.name} must be positive, got {value}")
        for lo, hi in (("side_min_m", "side_max_m"), ("corridor_width_min_m", "corridor_width_max_m"),
                       ("line_spacing_min_m", "line_spacing_max_m"),
                       ("room_area_min_m2", "room_area_max_m2"),
                       ("door_width_min_m", "door_width_max_m")):
            if getattr(self, lo) > getattr(self, hi):
                raise ConfigError(f"HouseConfig.{lo} must be <= HouseConfig.{hi}")
        if self.door_height_m >= self.wall_height_m:
            raise ConfigError("HouseConfig.door_height_m must be below wall_height_m")
        if self.max_attempts < 1:
            raise ConfigError("HouseConfig.max_attempts must be >= 1")

    @property
    def min_cell_m(self) -> float:
        """Smallest lattice cell: a room must fit between two corridors."""
        return self.min_room_side_m + self.corridor_width_max_m


def generate_house(seed: int, config: HouseConfig | None = None) -> SceneSpec:
    """Generate a furnished house, fully determined by ``seed`` (and the config).

    Raises :class:`SceneError` if no attempt out of ``config.max_attempts`` gives a house
    whose navigable space is a single connected component.
    """
    from dgnav.sim.navmesh import NavMesh  # navmesh depends on scene_spec only

    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError(f"generate_house: seed must be a non-negative int, got {seed!r}")
    config = config or HouseConfig()
    if not isinstance(config.furnish, FurnishConfig):
        raise ConfigError("HouseConfig.furnish must be a FurnishConfig")
    for attempt in range(config.max_attempts):
        rng = np.random.default_rng([int(seed), attempt])
        spec = _layout(int(seed), attempt, rng, config)
        if spec is None:  # doors could not connect every room
            continue
        spec = furnish(spec, rng, config.furnish)
        nav = NavMesh.from_scene(spec, agent_radius_m=config.furnish.agent_radius_m)
        if nav.num_components == 1 and nav.with_margin(config.furnish.follow_margin_m).num_components == 1:
            return spec
    raise SceneError(f"seed {seed}: no connected house in {config.max_attempts} attempts")


# --- rooms -----------------------------------------------------------------------------

def _split_block(rng, rect: Rect, corridor_sides: set[str], cfg: HouseConfig) -> list[Rect]:
    """Binary space partition of a block into rooms of at most a random target area."""
    target = rng.uniform(cfg.room_area_min_m2, cfg.room_area_max_m2)
    if rect.area_m2 <= target and max(rect.width_m, rect.depth_m) <= 2.5 * min(rect.width_m, rect.depth_m):
        return [rect]
    can_x = rect.width_m >= 2 * cfg.min_room_side_m  # a cut at x = const
    can_y = rect.depth_m >= 2 * cfg.min_room_side_m
    if not (can_x or can_y):
        return [rect]
    # Prefer the cut that keeps the corridor on both halves, unless it makes slivers.
    keep_x = bool(corridor_sides & {"bottom", "top"}) and not corridor_sides & {"left", "right"}
    keep_y = bool(corridor_sides & {"left", "right"}) and not corridor_sides & {"bottom", "top"}
    cut_x = rect.width_m >= rect.depth_m
    if keep_x and rect.width_m / 2 >= rect.depth_m / 3:
        cut_x = True
    if keep_y and rect.depth_m / 2 >= rect.width_m / 3:
        cut_x = False
    cut_x = can_x if not (can_x and can_y) else cut_x
    lo, hi = (rect.x0, rect.x1) if cut_x else (rect.y0, rect.y1)
    cut = quantise(rng.uniform(lo + cfg.min_room_side_m, hi - cfg.min_room_side_m))
    cut = min(max(cut, lo + cfg.min_room_side_m), hi - cfg.min_room_side_m)
    if cut_x:
        halves = [Rect(rect.x0, rect.y0, cut, rect.y1), Rect(cut, rect.y0, rect.x1, rect.y1)]
        sides = [corridor_sides - {"right"}, corridor_sides - {"left"}]
    else:
        halves = [Rect(rect.x0, rect.y0, rect.x1, cut), Rect(rect.x0, cut, rect.x1, rect.y1)]
        sides = [corridor_sides - {"top"}, corridor_sides - {"bottom"}]
    return [r for h, s in zip(halves, sides) for r in _split_block(rng, h, s, cfg)]


def _assign_types(rng, rects: list[Rect], halls: set[int]) -> list[str]:
    """Room types by size: the largest is the living room, the smallest a bathroom, ..."""
    types = ["hall" if k in halls else "" for k in range(len(rects))]
    order = sorted((k for k in range(len(rects)) if k not in halls),
                   key=lambda k: (-rects[k].area_m2, k))
    if not order:
        return types
    types[order[0]] = "living room"
    rest = order[1:]
    if len(rest) >= 2 and rects[rest[-1]].area_m2 <= 12.0:
        types[rest.pop()] = "bathroom"
    if rest:
        types[rest.pop(0)] = "kitchen"
    weights = {"bedroom": 4.0, "office": 1.5, "bathroom": 1.0, "dining room": 1.0, "kitchen": 0.3}
    for k in rest:
        names = [n for n in weights if n != "bathroom" or rects[k].area_m2 <= 12.0]
        p = np.array([weights[n] for n in names])
        types[k] = names[int(rng.choice(len(names), p=p / p.sum()))]
    return types


def _jitter_rgb(rng, rgb, amount=0.05):
    return tuple(round(float(min(1.0, max(0.0, v + rng.uniform(-amount, amount)))), 3) for v in rgb)


# --- putting it together ---------------------------------------------------------------

def _layout(seed: int, attempt: int, rng, cfg: HouseConfig) -> SceneSpec | None:
    width = quantise(rng.uniform(cfg.side_min_m, cfg.side_max_m), 0.1)
    depth = quantise(rng.uniform(cfg.side_min_m, cfg.side_max_m), 0.1)
    xs = [0.0] + lattice_lines(rng, width, cfg) + [width]
    ys = [0.0] + lattice_lines(rng, depth, cfg) + [depth]
    c = quantise(rng.uniform(cfg.corridor_width_min_m, cfg.corridor_width_max_m), 0.1)  # c/2 on the 5 cm grid
    chosen = choose_corridors(rng, xs, ys, cfg)
    chosen_set = set(chosen)

    def has(a, b):
        return (a, b) in chosen_set

    blocks, halls = [], set()
    for ci in range(len(xs) - 1):
        for cj in range(len(ys) - 1):
            x0, x1, y0, y1 = xs[ci], xs[ci + 1], ys[cj], ys[cj + 1]
            sides = {name for name, on in (
                ("left", has((x0, y0), (x0, y1))), ("right", has((x1, y0), (x1, y1))),
                ("bottom", has((x0, y0), (x1, y0))), ("top", has((x0, y1), (x1, y1)))) if on}
            h = c / 2
            rect = Rect(quantise(x0 + h * ("left" in sides)), quantise(y0 + h * ("bottom" in sides)),
                        quantise(x1 - h * ("right" in sides)), quantise(y1 - h * ("top" in sides)))
            if rect.area_m2 >= cfg.hall_min_area_m2 and sides and rng.random() < cfg.p_hall:
                halls.add(len(blocks))
                blocks.append(rect)
            else:
                for room_rect in _split_block(rng, rect, sides, cfg):
                    blocks.append(room_rect)
    types = _assign_types(rng, blocks, halls)
    rooms = []
    for k, (rect, room_type) in enumerate(zip(blocks, types)):
        colors = semantics.ROOM_COLORS[room_type]
        rooms.append(Room(k, room_type, rect, _jitter_rgb(rng, colors["floor"]),
                          _jitter_rgb(rng, colors["wall"])))
    # Corridor pieces; connected pieces form one region for door placement.
    uf = UnionFind()
    hallway = semantics.ROOM_COLORS["hallway"]
    floor_rgb, wall_rgb = _jitter_rgb(rng, hallway["floor"]), _jitter_rgb(rng, hallway["wall"])
    piece_nodes = {}
    for a, b in chosen:
        rid = len(rooms)
        rect = (Rect(quantise(a[0] - c / 2), a[1], quantise(a[0] + c / 2), b[1]) if a[0] == b[0]
                else Rect(a[0], quantise(a[1] - c / 2), b[0], quantise(a[1] + c / 2)))
        rooms.append(Room(rid, "hallway", rect, floor_rgb, wall_rgb))
        piece_nodes[rid] = (a, b)
        uf.union(("node", a), ("node", b))
    region_of = {r.room_id: r.room_id for r in rooms}
    first_piece = {}
    for rid, (a, _) in piece_nodes.items():
        region_of[rid] = first_piece.setdefault(uf.find(("node", a)), rid)
    doors = place_doors(rng, rooms, region_of, cfg)
    if not doors_connect(rooms, doors, region_of):
        return None
    walls = build_walls(rooms, doors, width, depth, cfg)
    return SceneSpec(
        scene_id=f"house_{seed:06d}", seed=seed, attempt=attempt,
        generator_version=GENERATOR_VERSION, width_m=width, depth_m=depth,
        wall_height_m=cfg.wall_height_m, wall_thickness_m=cfg.wall_thickness_m,
        rooms=tuple(rooms), walls=tuple(walls), doors=tuple(doors), objects=(),
        junctions=tuple(junctions(chosen, c)),
    )


def house_summary(specs) -> dict[str, dict[str, int]]:
    """Counts of room types, junction kinds, door kinds and object categories over specs."""
    counts: dict[str, dict[str, int]] = {"room types": {}, "junctions": {}, "doors": {},
                                         "categories": {}, "colors": {}}
    for spec in specs:
        for bucket, names in (("room types", [r.room_type for r in spec.rooms]),
                              ("junctions", [j.kind for j in spec.junctions]),
                              ("doors", [d.kind for d in spec.doors]),
                              ("categories", [o.category for o in spec.objects]),
                              ("colors", [o.color for o in spec.objects])):
            for name in names:
                counts[bucket][name] = counts[bucket].get(name, 0) + 1
    return {k: dict(sorted(v.items())) for k, v in counts.items()}
