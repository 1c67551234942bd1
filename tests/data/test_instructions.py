"""Instructions state facts that are really there: a test walks each reference path."""

import numpy as np
import pytest

from dgnav.data.instructions import ORDINALS, generate_instruction
from dgnav.data.path_facts import (
    LANDMARK_REACH_M,
    STOP_REACH_M,
    LandmarkPass,
    PathFacts,
    RoomVisit,
    Turn,
    analyse_path,
)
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


BANDS = {"r2r": (20, 40), "rxr": (60, 120)}  # clause words (the module doc)
NEVER_DROPPED = {"door", "exit", "enter", "stop_object", "stop_room"}


def clause_words(instr) -> int:
    return sum(len(instr.text[s.start:s.end].split()) for s in instr.sub_instructions)


def check_length(instr, facts):
    """The module doc's bands: the words are the clause words plus one per two-clause sentence;
    clause words pass the top only when nothing the cap drops is left, and fall short of the
    bottom only when every landmark and the last filler ("walk forward") are in."""
    lo, hi = BANDS[instr.style]
    subs, words = instr.sub_instructions, clause_words(instr)
    glue = [instr.text[a.end:b.start] for a, b in zip(subs, subs[1:])]
    assert instr.num_words == words + sum(g in (", then ", " and ") for g in glue)
    if words > hi:
        assert {f[0] for f in instr.facts} <= NEVER_DROPPED, instr.text
        assert "doorway into the next" not in instr.text  # that room change is dropped, others are not
    if words < lo:
        stop_id = facts.stop_object.object_id if facts.stop_object else None
        assert {f[1] for f in instr.facts if f[0] == "landmark"} == {lm.object_id for lm in facts.landmarks
                                                                     if lm.object_id != stop_id}, instr.text
        assert any(s.at_m == -0.5 for s in subs), instr.text  # the fillers are used up
    return words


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
            words = check_length(instr, facts)
            if style == "r2r" and 5 <= facts.length_m <= 20:  # the benchmark's R2R range
                assert 20 <= words <= 40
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


def many_turns(n_turns: int, n_landmarks: int, spacing_m: float = 2.0) -> PathFacts:
    """A path in one room: a 90-degree initial turn, then turns left and right every ``spacing_m``
    with a landmark just after each of the first ``n_landmarks``, ending at a stop object."""
    length = spacing_m * (n_turns + 2)
    turns = tuple(Turn(spacing_m * (k + 1), k + 1, 90.0 if k % 2 == 0 else -90.0) for k in range(n_turns))
    landmarks = tuple(LandmarkPass(100 + k, "sofa", "red", "left", spacing_m * (k + 1) + 0.5, 1.0, "living room")
                      for k in range(n_landmarks))
    stop = LandmarkPass(99, "bed", "blue", "right", length, 1.0, "living room")
    return PathFacts(length, 90.0, (RoomVisit("living room", 0, 0.0, length),), (), turns, landmarks, stop,
                     "living room")


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_word_cap_drops_the_lowest_priority_and_the_latest_first(seed):
    def kept(instr, kind):
        return [f for f in instr.facts if f[0] == kind]

    # R2R: 16 turns are more than 40 words: the landmarks go first, then the latest turns
    g = generate_instruction(many_turns(16, 4), np.random.default_rng(seed), "r2r")
    turns = [f[1] for f in kept(g, "turn")]
    assert 37 <= clause_words(g) <= 40 < g.num_words  # down to the cap a turn (<= 4 words) at a time; glue uncounted
    assert kept(g, "landmark") == [] and 0 < len(turns) < 16
    assert turns == list(range(1, len(turns) + 1))  # the earliest kept
    assert kept(g, "initial") and kept(g, "stop_object")
    # 8 turns fit: all kept, with a landmark
    g = generate_instruction(many_turns(8, 4), np.random.default_rng(seed), "r2r")
    assert [f[1] for f in kept(g, "turn")] == list(range(1, 9)) and len(kept(g, "landmark")) >= 1
    # RxR, 20 turns: "arrive" and the landmarks go, then some distances; every turn stays
    g = generate_instruction(many_turns(20, 8), np.random.default_rng(seed), "rxr")
    assert clause_words(g) <= 120 and kept(g, "arrive") == [] and kept(g, "landmark") == []
    assert kept(g, "move") and [f[1] for f in kept(g, "turn")] == list(range(1, 21))
    # RxR, 60 turns: the distances go too, then the latest turns; the initial turn stays
    g = generate_instruction(many_turns(60, 8), np.random.default_rng(seed), "rxr")
    turns = [f[1] for f in kept(g, "turn")]
    assert kept(g, "move") == [] and kept(g, "landmark") == [] and 0 < len(turns) < 60
    assert turns == list(range(1, len(turns) + 1)) and kept(g, "initial")
    for n_turns, n_landmarks, style in ((16, 4, "r2r"), (60, 8, "rxr")):
        facts = many_turns(n_turns, n_landmarks)
        check_length(generate_instruction(facts, np.random.default_rng(seed), style), facts)


def one_room(length_m: float = 6.0, initial_deg: float = 0.0, crossings=(), turns=()) -> PathFacts:
    """Facts of a path of ``length_m`` that stays in one bedroom, stopping in it (no stop object)."""
    return PathFacts(length_m, initial_deg, (RoomVisit("bedroom", 0, 0.0, length_m),), tuple(crossings),
                     tuple(turns), (), None, "bedroom")


@pytest.mark.parametrize("seed", [0, 1])
def test_the_initial_turn_is_left_for_a_counter_clockwise_angle(seed):
    for deg, side in ((90.0, "left"), (-90.0, "right"), (40.0, "left"), (-40.0, "right")):
        g = generate_instruction(one_room(initial_deg=deg), np.random.default_rng(seed), "r2r")
        assert ("initial", side) in g.facts


def test_doors_are_never_dropped_to_meet_the_word_cap():
    """Fifteen room changes (priority 8) and turns: the cap (40 clause words) drops the turns, never a
    room change, so the text stays above the cap (the module doc)."""
    from dgnav.data.path_facts import DoorCrossing

    rooms = ["bedroom", "kitchen"]
    crossings = [DoorCrossing(k, 1.0 + k, rooms[k % 2], rooms[(k + 1) % 2]) for k in range(15)]
    turns = [Turn(1.5 + k, k + 1, 90.0) for k in range(10)]
    for seed in range(3):
        g = generate_instruction(one_room(20.0, crossings=crossings, turns=turns), np.random.default_rng(seed), "r2r")
        assert sum(f[0] == "enter" for f in g.facts) == 15 and not any(f[0] == "turn" for f in g.facts)
        assert clause_words(g) > 40


def test_rxr_turn_sizes_say_slightly_below_60_and_sharply_above_120_degrees():
    words = {}
    for deg in (45.0, 135.0):
        texts = [generate_instruction(one_room(turns=[Turn(3.0, 1, deg)]), np.random.default_rng(s), "rxr").text
                 for s in range(30)]
        words[deg] = {w for w in ("slightly", "sharply") if any(w in t for t in texts)}
    assert words == {45.0: {"slightly"}, 135.0: {"sharply"}}


def test_a_turn_in_the_last_half_metre_is_left_to_the_stop():
    """A bend within 0.5 m of the end is not worth a clause (the stop clause follows at once)."""
    for seed in range(3):
        late = generate_instruction(one_room(turns=[Turn(5.7, 1, 90.0)]), np.random.default_rng(seed), "r2r")
        early = generate_instruction(one_room(turns=[Turn(5.0, 1, 90.0)]), np.random.default_rng(seed), "r2r")
        assert not any(f[0] == "turn" for f in late.facts) and ("turn", 1, "left") in early.facts


def test_a_door_past_the_third_is_not_counted():
    """ORDINALS stops at "third": a fourth door on the left is described without its count."""
    from dgnav.data.path_facts import DoorCrossing

    facts = one_room(crossings=[DoorCrossing(0, 3.0, "hallway", "bedroom", "left", 4)])
    for seed in range(3):
        g = generate_instruction(facts, np.random.default_rng(seed), "r2r")
        assert ("enter", "bedroom") in g.facts and not any(f[0] == "door" for f in g.facts)
