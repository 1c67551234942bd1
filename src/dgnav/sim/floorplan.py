"""Procedural single-floor houses: corridors, rooms, doors, walls; ``generate_house``.

The layout is built on a coarse lattice of interior lines. A subset of lattice edges becomes
corridors (width ``c``): a random spanning tree over the interior lattice nodes plus extra
edges and stubs to the outer walls, so corridor junctions are L (corner), T and X shaped.
Each lattice cell, shrunk by ``c / 2`` on every side that borders a corridor, is a block that
is either kept whole as an open hall or split (binary space partition) into rooms. Rooms get
types by size, doors follow a random spanning tree over the region adjacency graph (so every
room is reachable), open-plan rooms get wide openings. Walls are two-slab boxes along every
room boundary, each face painted in the colour of the room it faces. Furniture is placed by
:mod:`dgnav.sim.furnish`; a house whose navigable space is not one connected component is
rejected and regenerated from ``(seed, attempt + 1)``, deterministically.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from dgnav.errors import ConfigError, SceneError
from dgnav.sim import semantics
from dgnav.sim.furnish import FurnishConfig, furnish
from dgnav.sim.scene_spec import Door, Junction, Rect, Room, SceneSpec, WallSlab

GENERATOR_VERSION = 1
_EPS = 1e-6


def _q(value: float, step: float = 0.05) -> float:
    """Quantise a coordinate to ``step`` metres (keeps specs tidy and exactly comparable)."""
    return round(round(value / step) * step, 4)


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

    config = config or HouseConfig()
    for attempt in range(config.max_attempts):
        rng = np.random.default_rng([int(seed), attempt])
        spec = _layout(int(seed), attempt, rng, config)
        if spec is None:  # doors could not connect every room
            continue
        spec = furnish(spec, rng, config.furnish)
        if NavMesh.from_scene(spec, agent_radius_m=config.furnish.agent_radius_m).num_components == 1:
            return spec
    raise SceneError(f"seed {seed}: no connected house in {config.max_attempts} attempts")


# --- lattice and corridors -------------------------------------------------------------

def _lattice_lines(rng, length_m: float, cfg: HouseConfig) -> list[float]:
    """Interior line positions splitting ``[0, length]`` into cells >= ``min_cell_m``."""
    spacing = rng.uniform(cfg.line_spacing_min_m, cfg.line_spacing_max_m)
    n_cells = min(max(1, int(round(length_m / spacing))), int(length_m // cfg.min_cell_m))
    if n_cells <= 1:
        return []
    base = length_m / n_cells
    lines, prev = [], 0.0
    for k in range(1, n_cells):
        pos = _q(base * k + rng.uniform(-0.15, 0.15) * base)
        lo, hi = prev + cfg.min_cell_m, length_m - (n_cells - k) * cfg.min_cell_m
        pos = _q(min(max(pos, lo), hi))
        lines.append(pos)
        prev = pos
    return lines


class _UnionFind:
    def __init__(self):
        self.parent = {}

    def find(self, a):
        self.parent.setdefault(a, a)
        while self.parent[a] != a:
            self.parent[a] = self.parent[self.parent[a]]
            a = self.parent[a]
        return a

    def union(self, a, b) -> bool:
        ra, rb = self.find(a), self.find(b)
        if ra == rb:
            return False
        self.parent[rb] = ra
        return True


def _choose_corridors(rng, xs, ys, cfg):
    """Chosen lattice edges as (node_a, node_b) pairs of (x, y) points.

    ``xs`` / ``ys`` include the outer walls 0 and W / D; interior lines are xs[1:-1], ys[1:-1].
    """
    vx, hy = xs[1:-1], ys[1:-1]
    edges = [((x, ys[j]), (x, ys[j + 1])) for x in vx for j in range(len(ys) - 1)]
    edges += [((xs[i], y), (xs[i + 1], y)) for y in hy for i in range(len(xs) - 1)]
    if not edges:
        return []
    if not vx or not hy:  # parallel lines only: one full-length corridor keeps them connected
        line = rng.integers(len(vx) or len(hy))
        key = (lambda e: e[0][0] == vx[line]) if vx else (lambda e: e[0][1] == hy[line])
        return [e for e in edges if key(e)]
    interior = {(x, y) for x in vx for y in hy}
    inner = [e for e in edges if e[0] in interior and e[1] in interior]
    stubs = [e for e in edges if not (e[0] in interior and e[1] in interior)]
    uf, chosen = _UnionFind(), []
    for k in rng.permutation(len(inner)):
        a, b = inner[k]
        if uf.union(a, b) or rng.random() < cfg.p_extra_corridor:
            chosen.append(inner[k])
    chosen += [e for e in stubs if rng.random() < cfg.p_stub]
    if len(chosen) < 2:
        extra = [e for e in stubs if e not in chosen]
        for k in rng.permutation(len(extra))[: 2 - len(chosen)]:
            chosen.append(extra[k])
    return sorted(chosen)


def _junctions(chosen) -> list[Junction]:
    directions: dict[tuple, set] = {}
    for a, b in chosen:
        axis = "v" if a[0] == b[0] else "h"
        directions.setdefault(a, set()).add(axis + "+")
        directions.setdefault(b, set()).add(axis + "-")
    out = []
    for node, dirs in sorted(directions.items()):
        kind = {4: "X", 3: "T"}.get(len(dirs))
        if len(dirs) == 2 and {d[0] for d in dirs} == {"v", "h"}:
            kind = "L"
        if kind:
            out.append(Junction((node[0], node[1]), kind))
    return out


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
    cut = _q(rng.uniform(lo + cfg.min_room_side_m, hi - cfg.min_room_side_m))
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


# --- doors and walls -------------------------------------------------------------------

def _shared_segment(a: Rect, b: Rect):
    """(axis, coord, lo, hi) of the boundary two touching rectangles share, or None.

    axis "x": the shared wall runs along x at y = coord; "y": along y at x = coord.
    """
    for coord_a, coord_b, axis in ((a.x1, b.x0, "y"), (a.x0, b.x1, "y"), (a.y1, b.y0, "x"),
                                   (a.y0, b.y1, "x")):
        if abs(coord_a - coord_b) < _EPS:
            lo, hi = ((max(a.y0, b.y0), min(a.y1, b.y1)) if axis == "y"
                      else (max(a.x0, b.x0), min(a.x1, b.x1)))
            if hi - lo > _EPS:
                return axis, coord_a, lo, hi
    return None


def _place_doors(rng, rooms: list[Room], region_of: dict[int, int], cfg: HouseConfig) -> list[Door]:
    """Doors along a random spanning tree of the region graph, plus extra doors / openings."""
    min_len = cfg.door_width_max_m + 2 * cfg.door_margin_m
    candidates: dict[tuple[int, int], list] = {}
    for ia, ra in enumerate(rooms):
        for rb in rooms[ia + 1:]:
            if ra.room_type == "hallway" and rb.room_type == "hallway":
                continue
            seg = _shared_segment(ra.rect, rb.rect)
            if seg and seg[3] - seg[2] >= min_len:
                key = tuple(sorted((region_of[ra.room_id], region_of[rb.room_id])))
                candidates.setdefault(key, []).append((seg, ra.room_id, rb.room_id))
    type_of = {r.room_id: r.room_type for r in rooms}
    open_types = {"living room", "dining room", "kitchen", "hall"}

    def weight(key):
        hallway = "hallway" in (type_of[key[0]], type_of[key[1]])
        return rng.uniform(0.0, 1.0) + (0.0 if hallway else 1.0)

    keys = sorted(candidates)
    weights = {k: weight(k) for k in keys}
    uf, doors = _UnionFind(), []
    for key in sorted(keys, key=lambda k: weights[k]):
        tree_edge = uf.union(*key)
        kinds = {type_of[key[0]], type_of[key[1]]}
        if not tree_edge and (rng.random() >= cfg.p_extra_door or "bathroom" in kinds):
            continue
        options = candidates[key]
        seg, a, b = options[int(rng.integers(len(options)))]
        axis, coord, lo, hi = seg
        if "hall" in kinds and kinds <= open_types | {"hallway"}:
            wide = True
        else:
            wide = kinds <= open_types and rng.random() < cfg.p_open_plan
        if wide:
            width = math.floor(min(hi - lo - 2 * cfg.door_margin_m, rng.uniform(1.8, 3.2)) * 10) / 10
        else:
            width = _q(rng.uniform(cfg.door_width_min_m, cfg.door_width_max_m), 0.1)
        half = width / 2
        center = _q(rng.uniform(lo + cfg.door_margin_m + half, hi - cfg.door_margin_m - half))
        xy = (center, coord) if axis == "x" else (coord, center)
        doors.append(Door(len(doors), xy, width, axis, (a, b), "opening" if wide else "door"))
    return doors


def _subtract(intervals, lo, hi):
    out = []
    for a, b in intervals:
        if b <= lo or a >= hi:
            out.append((a, b))
            continue
        if a < lo:
            out.append((a, lo))
        if b > hi:
            out.append((hi, b))
    return out


def _build_walls(rooms: list[Room], doors: list[Door], width, depth, cfg) -> list[WallSlab]:
    """Two-slab walls along every room boundary, with door gaps and lintels."""
    t = cfg.wall_thickness_m
    lines: dict[tuple[str, float], list] = {}
    breaks: dict[tuple[str, float], set] = {}
    for room in rooms:
        r = room.rect
        sides = [("x", r.y0, r.x0, r.x1), ("x", r.y1, r.x0, r.x1),
                 ("y", r.x0, r.y0, r.y1), ("y", r.x1, r.y0, r.y1)]
        for axis, coord, lo, hi in sides:
            breaks.setdefault((axis, coord), set()).update((lo, hi))
            outer = coord in ((0.0, depth) if axis == "x" else (0.0, width))
            if room.room_type != "hallway" or outer:  # corridor sides facing rooms are room sides
                lines.setdefault((axis, coord), []).append((lo, hi))
    probe_spec = _Probe(rooms)
    slabs: list[WallSlab] = []
    for (axis, coord), spans in sorted(lines.items()):
        merged = []
        for lo, hi in sorted(spans):
            if merged and lo <= merged[-1][1] + _EPS:
                merged[-1] = (merged[-1][0], max(merged[-1][1], hi))
            else:
                merged.append((lo, hi))
        for door in doors:
            if door.axis == axis and abs((door.center[1] if axis == "x" else door.center[0]) - coord) < _EPS:
                c = door.center[0] if axis == "x" else door.center[1]
                merged = _subtract(merged, c - door.width_m / 2, c + door.width_m / 2)
                breaks[(axis, coord)].update((c - door.width_m / 2, c + door.width_m / 2))
        cuts = sorted(breaks[(axis, coord)])
        for lo, hi in merged:
            points = [lo] + [c for c in cuts if lo + _EPS < c < hi - _EPS] + [hi]
            for side in (-1, 1):
                run = None
                for a, b in zip(points[:-1], points[1:]):
                    mid = 0.5 * (a + b)
                    probe = (mid, coord + side * t) if axis == "x" else (coord + side * t, mid)
                    room = probe_spec.room_at(probe)
                    rid = room.room_id if room else None
                    if run and run[2] == rid and abs(run[1] - a) < _EPS:
                        run = (run[0], b, rid)
                        continue
                    if run and run[2] is not None:
                        slabs.append(_slab(axis, coord, side, run, probe_spec, t, cfg))
                    run = (a, b, rid)
                if run and run[2] is not None:
                    slabs.append(_slab(axis, coord, side, run, probe_spec, t, cfg))
    for door in doors:
        if door.kind != "door":
            continue
        cx, cy = door.center
        half = door.width_m / 2
        rect = (Rect(cx - half, cy - t / 2, cx + half, cy + t / 2) if door.axis == "x"
                else Rect(cx - t / 2, cy - half, cx + t / 2, cy + half))
        slabs.append(WallSlab(rect, cfg.door_height_m, cfg.wall_height_m,
                              semantics.DOOR_FRAME_RGB, -1, "door frame"))
    return slabs


def _slab(axis, coord, side, run, probe, t, cfg) -> WallSlab:
    lo, hi, rid = run
    n0, n1 = sorted((coord, coord + side * t / 2))
    rect = Rect(lo, n0, hi, n1) if axis == "x" else Rect(n0, lo, n1, hi)
    return WallSlab(rect, 0.0, cfg.wall_height_m, probe.rooms[rid].wall_rgb, rid)


class _Probe:
    """Point -> room lookup over the layout's rooms (rooms win over corridor pieces)."""

    def __init__(self, rooms: list[Room]):
        self.rooms = {r.room_id: r for r in rooms}
        self.order = sorted(rooms, key=lambda r: r.room_type == "hallway")

    def room_at(self, xy):
        for room in self.order:
            if room.rect.x0 < xy[0] < room.rect.x1 and room.rect.y0 < xy[1] < room.rect.y1:
                return room
        return None


# --- putting it together ---------------------------------------------------------------

def _layout(seed: int, attempt: int, rng, cfg: HouseConfig) -> SceneSpec | None:
    width = _q(rng.uniform(cfg.side_min_m, cfg.side_max_m), 0.1)
    depth = _q(rng.uniform(cfg.side_min_m, cfg.side_max_m), 0.1)
    xs = [0.0] + _lattice_lines(rng, width, cfg) + [width]
    ys = [0.0] + _lattice_lines(rng, depth, cfg) + [depth]
    c = _q(rng.uniform(cfg.corridor_width_min_m, cfg.corridor_width_max_m), 0.1)  # c/2 on the 5 cm grid
    chosen = _choose_corridors(rng, xs, ys, cfg)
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
            rect = Rect(_q(x0 + h * ("left" in sides)), _q(y0 + h * ("bottom" in sides)),
                        _q(x1 - h * ("right" in sides)), _q(y1 - h * ("top" in sides)))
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
    uf = _UnionFind()
    hallway = semantics.ROOM_COLORS["hallway"]
    floor_rgb, wall_rgb = _jitter_rgb(rng, hallway["floor"]), _jitter_rgb(rng, hallway["wall"])
    piece_nodes = {}
    for a, b in chosen:
        rid = len(rooms)
        rect = (Rect(_q(a[0] - c / 2), a[1], _q(a[0] + c / 2), b[1]) if a[0] == b[0]
                else Rect(a[0], _q(a[1] - c / 2), b[0], _q(a[1] + c / 2)))
        rooms.append(Room(rid, "hallway", rect, floor_rgb, wall_rgb))
        piece_nodes[rid] = (a, b)
        uf.union(("node", a), ("node", b))
    region_of = {r.room_id: r.room_id for r in rooms}
    first_piece = {}
    for rid, (a, _) in piece_nodes.items():
        region_of[rid] = first_piece.setdefault(uf.find(("node", a)), rid)
    doors = _place_doors(rng, rooms, region_of, cfg)
    if not _doors_connect(rooms, doors, region_of):
        return None
    walls = _build_walls(rooms, doors, width, depth, cfg)
    return SceneSpec(
        scene_id=f"house_{seed:06d}", seed=seed, attempt=attempt,
        generator_version=GENERATOR_VERSION, width_m=width, depth_m=depth,
        wall_height_m=cfg.wall_height_m, wall_thickness_m=cfg.wall_thickness_m,
        rooms=tuple(rooms), walls=tuple(walls), doors=tuple(doors), objects=(),
        junctions=tuple(_junctions(chosen)),
    )


def _doors_connect(rooms, doors, region_of) -> bool:
    uf = _UnionFind()
    for door in doors:
        uf.union(region_of[door.rooms[0]], region_of[door.rooms[1]])
    return len({uf.find(region_of[r.room_id]) for r in rooms}) == 1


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
