"""analyse_path's vectorised room sampling, corridor-entry search and landmark pre-filter (issue 50)
against the original kept here (:func:`reference_analyse_path`): the same facts, bit for bit, on long
paths through generated houses."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dgnav.data.path_facts import (
    LANDMARK_REACH_M,
    STOP_REACH_M,
    TURN_MIN_DEG,
    DoorCrossing,
    LandmarkPass,
    PathFacts,
    RoomVisit,
    Turn,
    _door_segment,
    _point_at,
    _project,
    _side,
    analyse_path,
)
from dgnav.errors import SceneError
from dgnav.sim.conventions import wrap_angle
from dgnav.sim.occupancy import object_aabb
from tests.conftest import built_house


def _segments_cross(p, q, a, b) -> float | None:
    """Parameter t in [0, 1] along p->q where it crosses segment a-b, else None."""
    r, s = q - p, b - a
    denom = r[0] * s[1] - r[1] * s[0]
    if abs(denom) < 1e-12:
        return None
    t = ((a[0] - p[0]) * s[1] - (a[1] - p[1]) * s[0]) / denom
    u = ((a[0] - p[0]) * r[1] - (a[1] - p[1]) * r[0]) / denom
    return float(t) if 0 <= t <= 1 and -1e-9 <= u <= 1 + 1e-9 else None


def reference_analyse_path(spec, path_xy, start_heading_rad: float) -> PathFacts:
    """The original :func:`analyse_path`."""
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
    for xy, at in zip(samples, sample_m):
        rtype, rid = region(xy)
        if visits and visits[-1].room_type == rtype:
            visits[-1] = RoomVisit(rtype, visits[-1].room_id, visits[-1].start_m, float(at))
        else:
            visits.append(RoomVisit(rtype, rid, float(at), float(at)))

    # Doors the path passes through, with "n-th door on the left" when leaving a corridor.
    crossings = []
    for door in spec.doors:
        a, b = _door_segment(door)
        for k in range(len(seg)):
            t = _segments_cross(path[k], path[k + 1], a, b)
            if t is None:
                continue
            at = float(cum[k] + t * seg_len[k])
            before = region(_point_at(path, cum, max(at - 0.35, 0.0)))
            after = region(_point_at(path, cum, min(at + 0.35, float(cum[-1]))))
            if before[1] == after[1] or before[0] == after[0] == "hallway":
                break  # touches the doorway without going through it
            side, ordinal = reference_count_door(spec, door, path, cum, at) if before[0] == "hallway" else (None, None)
            crossings.append(DoorCrossing(door.door_id, at, before[0], after[0], side, ordinal))
            break
    crossings.sort(key=lambda c: c.at_m)

    turns = []
    for k in range(1, len(seg)):
        angle = math.degrees(wrap_angle(headings[k] - headings[k - 1]))
        if abs(angle) >= TURN_MIN_DEG:
            turns.append(Turn(float(cum[k]), k, angle))

    landmarks, stop = [], None
    goal = path[-1]
    for obj in spec.objects:
        box = object_aabb(obj)
        centre = np.array(box.center)
        dist, at, direction = _project(path, cum, centre)
        reach = dist - 0.5 * min(box.width_m, box.depth_m)  # roughly footprint to path
        room = spec.room(obj.room_id).room_type
        if reach <= LANDMARK_REACH_M and region(path[min(np.searchsorted(cum, at), len(path) - 1)])[0] == room:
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



def reference_count_door(spec, door, path, cum, at_m: float):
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
    # Entry into this piece: where the path first comes inside it (sampled every 2 cm).
    entry = next((q for q in (_point_at(path, cum, s) for s in np.arange(0.0, at_m, 0.02))
                  if r.contains(q, margin_m=1e-6)), _point_at(path, cum, max(at_m - 1.0, 0.0)))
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


def long_paths(seed: int, count: int) -> tuple:
    """(spec, paths): each path the shortest paths through 2-4 random navigation-graph nodes in a
    row, as a relabelled goal's walked route and its way on."""
    spec, nav, graph = built_house(seed)
    rng = np.random.default_rng(seed)
    paths = []
    while len(paths) < count:
        stops = graph.nodes[rng.choice(len(graph.nodes), int(rng.integers(3, 6)), replace=False)]
        try:
            legs = [nav.shortest_path(a, b) for a, b in zip(stops[:-1], stops[1:])]
        except SceneError:
            continue
        paths.append(np.concatenate([legs[0]] + [leg[1:] for leg in legs[1:]]))
    return spec, paths


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_path_facts_are_the_originals_bit_for_bit(seed):
    spec, paths = long_paths(seed, 20)
    rng = np.random.default_rng(seed)
    facts = []
    for path in paths:
        heading = float(rng.uniform(-math.pi, math.pi))
        got, want = analyse_path(spec, path, heading), reference_analyse_path(spec, path, heading)
        assert got == want  # frozen dataclasses: every float equal
        facts.append(got)
    assert sum(len(f.landmarks) for f in facts) > 10 and any(f.stop_object for f in facts)
    assert sum(c.ordinal is not None for f in facts for c in f.crossings) >= 3  # corridor-side doors counted
    assert len({v.room_type for f in facts for v in f.visits}) >= 4


def test_path_facts_of_short_and_degenerate_paths_are_the_originals():
    spec, nav, graph = built_house(0)
    a = graph.nodes[0]
    for path in (np.stack([a, a + (0.01, 0.0)]), np.stack([a, a, a + (0.3, 0.2)]), np.stack([a, a + (2.0, 0.0)])):
        assert analyse_path(spec, path, 0.4) == reference_analyse_path(spec, path, 0.4)
    for facts in (analyse_path, reference_analyse_path):  # a single point: no segment to project onto
        with pytest.raises(ValueError):
            facts(spec, np.stack([a, a]), 0.4)
