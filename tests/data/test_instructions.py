"""Instructions state facts that are really there: a test walks each reference path."""

import numpy as np
import pytest

from dgnav.data.instructions import ORDINALS, generate_instruction
from dgnav.data.path_facts import LANDMARK_REACH_M, STOP_REACH_M, analyse_path
from dgnav.sim.occupancy import object_aabb
from tests.conftest import built_house


def dense(path, step=0.02):
    out = [path[0]]
    for a, b in zip(path[:-1], path[1:]):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
        out += [a + (b - a) * t for t in np.linspace(0, 1, n + 1)[1:]]
    return np.array(out)


def aabb_distance(box, pts):
    dx = np.maximum(np.maximum(box.x0 - pts[:, 0], 0), pts[:, 0] - box.x1)
    dy = np.maximum(np.maximum(box.y0 - pts[:, 1], 0), pts[:, 1] - box.y1)
    return np.hypot(dx, dy)


def side_of(direction, offset):
    return "left" if direction[0] * offset[1] - direction[1] * offset[0] > 0 else "right"


def recount_door(spec, nav, door, pts):
    """Ordinal of ``door`` among wall gaps on its wall line, found by probing the occupancy grid."""
    piece = next(spec.room(r) for r in door.rooms if spec.room(r).room_type == "hallway")
    axis = 0 if door.axis == "x" else 1  # coordinate that varies along the wall
    inside = [p for p in pts if piece.rect.contains(p)]
    entry = inside[0]
    c = np.asarray(door.center)
    sign = np.sign(c[axis] - entry[axis])
    probes = np.arange(entry[axis], c[axis], sign * nav.cell_m)
    wall = c[1 - axis]
    xy = np.zeros((len(probes), 2))
    xy[:, axis], xy[:, 1 - axis] = probes, wall
    i, j = nav.grid.cell_of(xy)
    occupied = nav.occupied[i, j]
    # Gaps (free runs) that start after the entry point and before this door's own gap; a gap
    # the path enters the corridor through is behind the agent and not counted.
    own = np.abs(probes - c[axis]) <= door.width_m / 2 + nav.cell_m
    free = ~occupied & ~own
    return len(np.flatnonzero(free[1:] & ~free[:-1])) + 1


@pytest.mark.parametrize("seed", [3, 7, 12, 21])
def test_instruction_facts_hold_on_the_path(seed):
    spec, nav, graph = built_house(seed)
    rng = np.random.default_rng(seed)
    objects = {o.object_id: o for o in spec.objects}
    doors = {d.door_id: d for d in spec.doors}
    checked = {"landmark": 0, "door": 0, "turn": 0, "stop_object": 0}
    for _ in range(25):
        a, b = rng.choice(graph.num_nodes, 2, replace=False)
        path = graph.nodes[graph.shortest_node_path(a, b)]
        facts = analyse_path(spec, path, float(rng.uniform(-3, 3)))
        for style in ("r2r", "rxr"):
            instr = generate_instruction(facts, rng, style)
            text = instr.text.lower()
            pts = dense(path)
            for fact in instr.facts:
                kind = fact[0]
                if kind == "landmark":
                    obj = objects[fact[1]]
                    assert f"{obj.color} {obj.category}" in text
                    d = aabb_distance(object_aabb(obj), pts)
                    assert d.min() <= LANDMARK_REACH_M + 0.05
                    k = int(np.argmin(np.linalg.norm(pts - np.array(object_aabb(obj).center), axis=1)))
                    k = min(max(k, 1), len(pts) - 2)
                    if fact[2]:
                        direction = pts[k + 1] - pts[k - 1]
                        assert side_of(direction, np.array(object_aabb(obj).center) - pts[k]) == fact[2]
                    checked[kind] += 1
                elif kind == "door" and fact[2] is not None:
                    door = doors[fact[1]]
                    assert f"{ORDINALS[fact[2]]} door" in text or f"{ORDINALS[fact[2]]} doorway" in text
                    assert recount_door(spec, nav, door, pts) == fact[2]
                    assert f"on the {fact[3]}" in text or f"on your {fact[3]}" in text
                    checked[kind] += 1
                elif kind == "turn":
                    k = fact[1]
                    u, v = path[k] - path[k - 1], path[k + 1] - path[k]
                    cross = u[0] * v[1] - u[1] * v[0]
                    if fact[2] != "around":
                        assert (cross > 0) == (fact[2] == "left")
                    checked[kind] += 1
                elif kind == "stop_object":
                    obj = objects[fact[1]]
                    assert f"{obj.color} {obj.category}" in text
                    assert aabb_distance(object_aabb(obj), path[-1:])[0] <= STOP_REACH_M + 0.05
                    checked[kind] += 1
            if style == "r2r" and 5 <= facts.length_m <= 25:
                assert 15 <= instr.num_words <= 60
            if style == "rxr" and facts.length_m >= 12:
                assert 40 <= instr.num_words <= 150
    assert checked["landmark"] > 10 and checked["turn"] > 5 and checked["stop_object"] > 3


def test_counted_doors_appear():
    # Across houses, some instructions count doors beyond the first.
    ordinals = set()
    for seed in (7, 12, 21, 30):
        spec, nav, graph = built_house(seed)
        rng = np.random.default_rng(0)
        for _ in range(40):
            a, b = rng.choice(graph.num_nodes, 2, replace=False)
            facts = analyse_path(spec, graph.nodes[graph.shortest_node_path(a, b)], 0.0)
            ordinals |= {c.ordinal for c in facts.crossings if c.ordinal}
    assert {1, 2} <= ordinals


def test_deterministic_given_the_rng():
    spec, _, graph = built_house(7)
    facts = analyse_path(spec, graph.nodes[graph.shortest_node_path(0, graph.num_nodes - 1)], 0.5)
    a = generate_instruction(facts, np.random.default_rng(5), "r2r").text
    b = generate_instruction(facts, np.random.default_rng(5), "r2r").text
    c = generate_instruction(facts, np.random.default_rng(6), "r2r").text
    assert a == b and a != c


@pytest.mark.parametrize("style", ["r2r", "rxr"])
def test_sub_instructions_cover_the_text_in_path_order(style):
    spec, _, graph = built_house(12)
    rng = np.random.default_rng(1)
    for _ in range(10):
        a, b = rng.choice(graph.num_nodes, 2, replace=False)
        facts = analyse_path(spec, graph.nodes[graph.shortest_node_path(a, b)], 0.3)
        g = generate_instruction(facts, rng, style)
        subs = g.sub_instructions
        assert len(subs) == len(g.facts) > 0
        assert [s.at_m for s in subs] == sorted(s.at_m for s in subs)  # text order is path order
        assert subs[-1 if style == "r2r" else -2].at_m == pytest.approx(facts.length_m)  # the stop
        # between and around the spans only the sentence glue is left
        glue, end = [], 0
        for s in subs:
            assert s.start >= end and s.end > s.start and g.text[s.start].isalpha()
            glue.append(g.text[end:s.start])
            end = s.end
        assert set(glue[1:]) <= {". ", ", then ", " and "} and glue[0] == "" and g.text[end:] == "."
