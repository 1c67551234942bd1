"""What a reference path does in a scene: rooms, doors, turns, landmarks, where it stops.

:func:`analyse_path` walks a floor-frame polyline through a :class:`SceneSpec` and returns
:class:`PathFacts`, the material the instruction generator turns into words. Positions
along the path are arc lengths ``at_m`` from the start. Sides are relative to the direction
of travel ("left" = counter-clockwise).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dgnav.sim.conventions import wrap_angle
from dgnav.sim.occupancy import object_aabb
from dgnav.sim.scene_spec import Door, SceneSpec

TURN_MIN_DEG = 35.0  # a bend smaller than this is "straight on"
AROUND_MIN_DEG = 150.0
LANDMARK_REACH_M = 1.6  # an object this close to the path (footprint to polyline) is passed
STOP_REACH_M = 2.0


@dataclass(frozen=True)
class RoomVisit:
    room_type: str
    room_id: int  # the first room or corridor piece of the visit
    start_m: float
    end_m: float


@dataclass(frozen=True)
class DoorCrossing:
    door_id: int
    at_m: float
    from_type: str
    to_type: str
    side: str | None = None  # "left" / "right" for a door in a corridor's side wall; "ahead" at its end
    ordinal: int | None = None  # 1 = the first door on that side since entering the corridor


@dataclass(frozen=True)
class Turn:
    at_m: float
    vertex: int
    angle_deg: float  # signed, counter-clockwise positive

    @property
    def direction(self) -> str:
        if abs(self.angle_deg) >= AROUND_MIN_DEG:
            return "around"
        return "left" if self.angle_deg > 0 else "right"


@dataclass(frozen=True)
class LandmarkPass:
    object_id: int
    category: str
    color: str
    side: str  # "left", "right", or "" when the path bends beside the object
    at_m: float
    distance_m: float
    room_type: str


@dataclass(frozen=True)
class PathFacts:
    length_m: float
    initial_turn_deg: float  # from the start heading to the first segment, CCW positive
    visits: tuple[RoomVisit, ...]
    crossings: tuple[DoorCrossing, ...]
    turns: tuple[Turn, ...]
    landmarks: tuple[LandmarkPass, ...]
    stop_object: LandmarkPass | None
    goal_room_type: str


def _side(direction: np.ndarray, offset: np.ndarray) -> str:
    return "left" if direction[0] * offset[1] - direction[1] * offset[0] > 0 else "right"


def _project(path: np.ndarray, cum: np.ndarray, q: np.ndarray) -> tuple[float, float, np.ndarray]:
    """(distance to the polyline, arc length of the closest point, segment direction)."""
    a, b = path[:-1], path[1:]
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", q - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12), 0, 1)
    closest = a + t[:, None] * ab
    d = np.linalg.norm(q - closest, axis=1)
    k = int(np.argmin(d))
    seg_len = np.linalg.norm(ab[k])
    return float(d[k]), float(cum[k] + t[k] * seg_len), ab[k] / max(seg_len, 1e-12)


def _first_crossings(path: np.ndarray, ends: np.ndarray) -> list[tuple[int, float] | None]:
    """For each door segment a-b (``ends`` (D, 2, 2)), the first path segment k (of ``path`` (K, 2))
    that crosses it and the parameter t in [0, 1] along that segment, or None: the test of two
    segments, p->q against a-b, over all (door, segment) pairs at once (the arithmetic of the scalar
    test it replaced, kept in tests/data/test_path_facts_reference.py)."""
    p, r = path[:-1][None], (path[1:] - path[:-1])[None]  # (1, K-1, 2)
    a, s = ends[:, None, 0], (ends[:, 1] - ends[:, 0])[:, None]  # (D, 1, 2)
    denom = r[..., 0] * s[..., 1] - r[..., 1] * s[..., 0]  # (D, K-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = ((a[..., 0] - p[..., 0]) * s[..., 1] - (a[..., 1] - p[..., 1]) * s[..., 0]) / denom
        u = ((a[..., 0] - p[..., 0]) * r[..., 1] - (a[..., 1] - p[..., 1]) * r[..., 0]) / denom
    hit = (np.abs(denom) >= 1e-12) & (0 <= t) & (t <= 1) & (-1e-9 <= u) & (u <= 1 + 1e-9)  # (D, K-1)
    first = hit.argmax(1)
    return [(int(k), float(t[d, k])) if hit[d, k] else None for d, k in enumerate(first)]


def _door_segment(door: Door) -> tuple[np.ndarray, np.ndarray]:
    c = np.asarray(door.center, float)
    half = np.array([door.width_m / 2, 0.0]) if door.axis == "x" else np.array([0.0, door.width_m / 2])
    return c - half, c + half


def analyse_path(spec: SceneSpec, path_xy, start_heading_rad: float) -> PathFacts:
    path = np.asarray(path_xy, float).reshape(-1, 2)
    seg = np.diff(path, axis=0)
    seg_len = np.linalg.norm(seg, axis=1)
    keep = np.concatenate([[True], seg_len > 1e-6])
    path = path[keep]
    seg = np.diff(path, axis=0)
    seg_len = np.linalg.norm(seg, axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    headings = np.arctan2(seg[:, 1], seg[:, 0])
    initial = math.degrees(wrap_angle(headings[0] - start_heading_rad)) if len(seg) else 0.0

    def region(xy):
        room = spec.room_at(xy)
        return (room.room_type, room.room_id) if room else ("outside", -1)

    # Rooms: sample every 10 cm, collapse runs of the same room type (corridor pieces join).
    samples = np.concatenate([np.linspace(0, 1, max(2, int(math.ceil(L / 0.1))), endpoint=False)[:, None] * s + a
                              for a, s, L in zip(path[:-1], seg, seg_len)] + [path[-1:]])
    sample_m = np.concatenate([cum[k] + np.linspace(0, 1, max(2, int(math.ceil(L / 0.1))), endpoint=False) * L
                               for k, L in enumerate(seg_len)] + [cum[-1:]])
    visits: list[RoomVisit] = []
    for (rtype, rid), at in zip(_regions(spec, samples), sample_m):
        if visits and visits[-1].room_type == rtype:
            visits[-1] = RoomVisit(rtype, visits[-1].room_id, visits[-1].start_m, float(at))
        else:
            visits.append(RoomVisit(rtype, rid, float(at), float(at)))

    # Doors the path passes through, with "n-th door on the left" when leaving a corridor.
    crossings = []
    ends = np.array([_door_segment(door) for door in spec.doors]).reshape(-1, 2, 2)  # (D, 2, 2)
    for door, first in zip(spec.doors, _first_crossings(path, ends) if len(seg) else []):
        if first is None:
            continue
        k, t = first
        at = float(cum[k] + t * seg_len[k])
        before = region(_point_at(path, cum, max(at - 0.35, 0.0)))
        after = region(_point_at(path, cum, min(at + 0.35, float(cum[-1]))))
        if before[1] == after[1] or before[0] == after[0] == "hallway":
            continue  # touches the doorway without going through it
        side, ordinal = _count_door(spec, door, path, cum, at) if before[0] == "hallway" else (None, None)
        crossings.append(DoorCrossing(door.door_id, at, before[0], after[0], side, ordinal))
    crossings.sort(key=lambda c: c.at_m)

    turns = []
    for k in range(1, len(seg)):
        angle = math.degrees(wrap_angle(headings[k] - headings[k - 1]))
        if abs(angle) >= TURN_MIN_DEG:
            turns.append(Turn(float(cum[k]), k, angle))

    landmarks, stop = [], None
    goal = path[-1]
    boxes = _object_boxes(spec)
    lower_m = _distance_lower_bounds(path, np.array([box.center for box in boxes]).reshape(-1, 2))
    for obj, box, low_m in zip(spec.objects, boxes, lower_m):
        centre = np.array(box.center)
        half_m = 0.5 * min(box.width_m, box.depth_m)
        room = spec.room(obj.room_id).room_type
        # an object whose centre is farther from every segment's bounding box than the reach (1 um to
        # spare for rounding) is no landmark: the projection onto the path is skipped
        passed = low_m - half_m <= LANDMARK_REACH_M + 1e-6
        if passed:
            dist, at, direction = _project(path, cum, centre)
            reach = dist - half_m  # roughly footprint to path
            passed = reach <= LANDMARK_REACH_M
        if passed and region(path[min(np.searchsorted(cum, at), len(path) - 1)])[0] == room:
            side = _side(direction, centre - _point_at(path, cum, at))
            k = int(np.argmin(np.abs(cum - at)))  # near a bend the side is ambiguous: say none
            if abs(cum[k] - at) < 0.5 and 0 < k < len(path) - 1:
                bend = wrap_angle(headings[k] - headings[k - 1])
                if abs(math.degrees(bend)) >= TURN_MIN_DEG:
                    side = ""
            landmarks.append(LandmarkPass(obj.object_id, obj.category, obj.color, side, at, max(reach, 0.0), room))
        goal_gap = np.linalg.norm(centre - goal) - 0.5 * min(box.width_m, box.depth_m)
        if goal_gap <= STOP_REACH_M and room == region(goal)[0] and (stop is None or goal_gap < stop.distance_m):
            stop = LandmarkPass(obj.object_id, obj.category, obj.color, "", float(cum[-1]), float(goal_gap), room)
    landmarks.sort(key=lambda lm: (lm.at_m, lm.object_id))
    return PathFacts(float(cum[-1]), initial, tuple(visits), tuple(crossings), tuple(turns), tuple(landmarks),
                     stop, region(goal)[0])


_last_boxes: list = [None, []]  # (the last scene analysed, its objects' bounding boxes)


def _object_boxes(spec: SceneSpec) -> list:
    """:func:`~dgnav.sim.occupancy.object_aabb` of every object of ``spec``, kept for the last scene
    (a frozen spec: relabelling analyses hundreds of paths through one house in a row)."""
    if _last_boxes[0] is not spec:
        _last_boxes[:] = [spec, [object_aabb(obj) for obj in spec.objects]]
    return _last_boxes[1]


def _regions(spec: SceneSpec, points: np.ndarray) -> list[tuple[str, int]]:
    """(room type, room id) of each point (N, 2) as ``analyse_path``'s ``region`` gives it: the first
    room containing it, else the first corridor piece, else ("outside", -1) (the comparisons of
    :meth:`~dgnav.sim.scene_spec.Rect.contains`, over all points at once)."""
    x, y = points[:, 0], points[:, 1]
    first = {False: np.full(len(points), -1), True: np.full(len(points), -1)}  # by "is a corridor piece"
    for k, room in enumerate(spec.rooms):
        r, pick = room.rect, first[room.room_type == "hallway"]
        inside = (r.x0 <= x) & (x <= r.x1) & (r.y0 <= y) & (y <= r.y1)
        pick[(pick < 0) & inside] = k
    chosen = np.where(first[False] >= 0, first[False], first[True])
    return [(spec.rooms[k].room_type, spec.rooms[k].room_id) if k >= 0 else ("outside", -1) for k in chosen]


def _distance_lower_bounds(path: np.ndarray, points: np.ndarray) -> np.ndarray:
    """A lower bound (N,) in metres on each point's distance to the polyline ``path`` (K, 2): the
    distance to the nearest segment's bounding box (-inf for a path without segments)."""
    if len(path) < 2 or not len(points):
        return np.full(len(points), -np.inf)
    lo, hi = np.minimum(path[:-1], path[1:]), np.maximum(path[:-1], path[1:])  # (S, 2)
    gap = np.maximum(np.maximum(lo[None] - points[:, None], points[:, None] - hi[None]), 0.0)  # (N, S, 2)
    return np.sqrt((gap ** 2).sum(-1)).min(1)


def _point_at(path: np.ndarray, cum: np.ndarray, at: float) -> np.ndarray:
    k = int(np.clip(np.searchsorted(cum, at) - 1, 0, len(path) - 2))
    t = (at - cum[k]) / max(cum[k + 1] - cum[k], 1e-12)
    return path[k] + t * (path[k + 1] - path[k])


def _points_at(path: np.ndarray, cum: np.ndarray, at: np.ndarray) -> np.ndarray:
    """:func:`_point_at` of many arc lengths (N,) -> (N, 2), with the same arithmetic."""
    k = np.clip(np.searchsorted(cum, at) - 1, 0, len(path) - 2)
    t = (at - cum[k]) / np.maximum(cum[k + 1] - cum[k], 1e-12)
    return path[k] + t[:, None] * (path[k + 1] - path[k])


def _count_door(spec: SceneSpec, door: Door, path, cum, at_m: float) -> tuple[str | None, int | None]:
    """Side ("left" / "right" / "ahead") and ordinal of ``door`` seen from the corridor piece it opens off.

    The ordinal counts doors in the same wall line, on the same side, whose centres lie between
    the point where the path entered that corridor piece and this door.
    """
    piece = next((spec.room(r) for r in door.rooms if spec.room(r).room_type == "hallway"), None)
    if piece is None:
        return None, None
    r = piece.rect
    along_x = r.width_m >= r.depth_m  # the corridor's long axis
    if (door.axis == "x") != along_x:
        return "ahead", None  # the door closes the corridor's end
    # Entry into this piece: where the path first comes inside it (sampled every 2 cm; the test of
    # Rect.contains with a 1 um margin, on all samples at once).
    s = np.arange(0.0, at_m, 0.02)
    q, m = _points_at(path, cum, s), 1e-6
    inside = np.flatnonzero((r.x0 - m <= q[:, 0]) & (q[:, 0] <= r.x1 + m) & (r.y0 - m <= q[:, 1])
                            & (q[:, 1] <= r.y1 + m))
    entry = _point_at(path, cum, s[inside[0]] if len(inside) else max(at_m - 1.0, 0.0))
    axis = 0 if along_x else 1
    c = np.asarray(door.center, float)
    travel = np.sign(c[axis] - entry[axis]) or 1.0
    direction = np.zeros(2)
    direction[axis] = travel
    side = _side(direction, c - entry)
    wall = c[1 - axis]
    ordinal = 1
    for other in spec.doors:
        if other.door_id == door.door_id or other.axis != door.axis:
            continue
        o = np.asarray(other.center, float)
        if abs(o[1 - axis] - wall) > 1e-6:
            continue
        # Ahead of the entry point (a doorway the path came in through is behind) and before this door.
        if other.width_m / 2 < (o[axis] - entry[axis]) * travel < (c[axis] - entry[axis]) * travel:
            ordinal += 1
    return side, ordinal
