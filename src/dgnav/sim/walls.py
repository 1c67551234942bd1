"""Doors between regions and the two-slab walls along every room boundary.

Doors follow a random spanning tree of the region adjacency graph (corridor-room joins
preferred), so every room is reachable; extra doors and wide open-plan openings are added
with configured probabilities. Walls are built per boundary line: merged room-side
intervals, door gaps cut out, and one slab per side painted in the colour of the room it faces.
"""

from __future__ import annotations

import math

from dgnav.sim import semantics
from dgnav.sim.corridors import UnionFind, quantise
from dgnav.sim.scene_spec import Door, Rect, Room, WallSlab, find_room

_EPS = 1e-6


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


def place_doors(rng, rooms: list[Room], region_of: dict[int, int], cfg) -> list[Door]:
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
    uf, doors = UnionFind(), []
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
            width = quantise(rng.uniform(cfg.door_width_min_m, cfg.door_width_max_m), 0.1)
        half = width / 2
        low, high = lo + cfg.door_margin_m + half, hi - cfg.door_margin_m - half
        # a wall exactly as long as the widest door and its margins can leave high a float step below
        # low (house 208: numpy then raised "high - low < 0"); the door is then centred, the draw the same
        center = quantise(rng.uniform(low, max(low, high)))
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


def build_walls(rooms: list[Room], doors: list[Door], width, depth, cfg) -> list[WallSlab]:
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
    by_id = {r.room_id: r for r in rooms}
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
                    room = find_room(rooms, probe, margin_m=-1e-9)
                    rid = room.room_id if room else None
                    if run and run[2] == rid and abs(run[1] - a) < _EPS:
                        run = (run[0], b, rid)
                        continue
                    if run and run[2] is not None:
                        slabs.append(_slab(axis, coord, side, run, by_id, t, cfg))
                    run = (a, b, rid)
                if run and run[2] is not None:
                    slabs.append(_slab(axis, coord, side, run, by_id, t, cfg))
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


def _slab(axis, coord, side, run, by_id, t, cfg) -> WallSlab:
    lo, hi, rid = run
    n0, n1 = sorted((coord, coord + side * t / 2))
    rect = Rect(lo, n0, hi, n1) if axis == "x" else Rect(n0, lo, n1, hi)
    return WallSlab(rect, 0.0, cfg.wall_height_m, by_id[rid].wall_rgb, rid)


def doors_connect(rooms, doors, region_of) -> bool:
    uf = UnionFind()
    for door in doors:
        uf.union(region_of[door.rooms[0]], region_of[door.rooms[1]])
    return len({uf.find(region_of[r.room_id]) for r in rooms}) == 1
