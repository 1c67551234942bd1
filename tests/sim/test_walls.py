"""Doors and two-slab walls on hand-built room layouts with hand-worked answers."""

import numpy as np

from dgnav.sim.floorplan import HouseConfig
from dgnav.sim.scene_spec import Door, Rect, Room
from dgnav.sim.walls import _shared_segment, build_walls, doors_connect, place_doors

A_RGB, B_RGB, H_RGB = (0.1, 0.2, 0.3), (0.7, 0.6, 0.5), (0.9, 0.9, 0.9)


def _room(k, kind, rect, rgb=A_RGB):
    return Room(k, kind, rect, (0.5, 0.5, 0.5), rgb)


def _two_rooms():
    return [_room(0, "bedroom", Rect(0, 0, 4, 4), A_RGB), _room(1, "office", Rect(4, 0, 8, 4), B_RGB)]


def test_shared_segment_of_touching_rooms():
    # a right of b's left edge at x = 4, overlapping in y from 1 to 3: a wall along y
    assert _shared_segment(Rect(0, 0, 4, 3), Rect(4, 1, 6, 5)) == ("y", 4.0, 1.0, 3.0)
    # b above a at y = 3, overlapping in x from 2 to 4: a wall along x
    assert _shared_segment(Rect(0, 0, 4, 3), Rect(2, 3, 6, 5)) == ("x", 3.0, 2.0, 4.0)
    assert _shared_segment(Rect(0, 0, 4, 3), Rect(5, 0, 6, 3)) is None  # apart


def test_walls_are_two_half_thickness_slabs_each_in_the_colour_of_its_room():
    """Two 4 x 4 m rooms side by side in an 8 x 4 m house, t = 0.1 m: the shared wall at x = 4
    is a 5 cm slab per side (room 0's colour on its left, room 1's on its right); outer walls
    get only their inner slab. 8 slabs in all."""
    rooms = _two_rooms()
    slabs = build_walls(rooms, [], 8.0, 4.0, HouseConfig())
    got = {(s.rect.x0, s.rect.y0, s.rect.x1, s.rect.y1, s.room_id, s.rgb) for s in slabs}
    assert got == {
        (0.0, 0.0, 4.0, 0.05, 0, A_RGB), (4.0, 0.0, 8.0, 0.05, 1, B_RGB),  # bottom, y = 0
        (0.0, 3.95, 4.0, 4.0, 0, A_RGB), (4.0, 3.95, 8.0, 4.0, 1, B_RGB),  # top, y = 4
        (0.0, 0.0, 0.05, 4.0, 0, A_RGB), (7.95, 0.0, 8.0, 4.0, 1, B_RGB),  # outer left / right
        (3.95, 0.0, 4.0, 4.0, 0, A_RGB), (4.0, 0.0, 4.05, 4.0, 1, B_RGB),  # the shared wall
    }
    assert all(s.z0_m == 0.0 and s.z1_m == 2.6 and s.category == "wall" for s in slabs)


def test_a_door_cuts_the_shared_wall_and_gets_a_lintel():
    """A 1 m door centred at (4, 2) in the shared wall: both slabs split at y = 1.5 and 2.5,
    and a door-frame slab spans the gap, full wall thickness, from door height to the ceiling."""
    rooms = _two_rooms()
    door = Door(0, (4.0, 2.0), 1.0, "y", (0, 1))
    slabs = build_walls(rooms, [door], 8.0, 4.0, HouseConfig())
    shared = sorted((s.rect.x0, s.rect.y0, s.rect.x1, s.rect.y1) for s in slabs
                    if s.category == "wall" and 3.9 < s.rect.center[0] < 4.1)
    assert shared == [(3.95, 0.0, 4.0, 1.5), (3.95, 2.5, 4.0, 4.0), (4.0, 0.0, 4.05, 1.5), (4.0, 2.5, 4.05, 4.0)]
    (lintel,) = [s for s in slabs if s.category == "door frame"]
    assert (lintel.rect.x0, lintel.rect.y0, lintel.rect.x1, lintel.rect.y1) == (3.95, 1.5, 4.05, 2.5)
    assert (lintel.z0_m, lintel.z1_m) == (2.1, 2.6)


def test_doors_keep_their_margin_from_the_ends_of_a_short_shared_wall():
    """Rooms sharing only y in [2.4, 4] at x = 4 (1.6 m: a 1.1 m door plus two 0.25 m margins):
    the door's edges stay door_margin_m from both ends (up to the 2.5 cm of the 5 cm grid)."""
    cfg = HouseConfig()
    rooms = [_room(0, "bedroom", Rect(0, 0, 4, 4)), _room(1, "office", Rect(4, 2.4, 8, 6))]
    for seed in range(40):
        (door,) = place_doors(np.random.default_rng(seed), rooms, {0: 0, 1: 1}, cfg)
        half = door.width_m / 2
        assert door.axis == "y" and door.center[0] == 4.0 and door.kind == "door"
        assert door.center[1] - half >= 2.4 + cfg.door_margin_m - 0.025 - 1e-9, (seed, door)
        assert door.center[1] + half <= 4.0 - cfg.door_margin_m + 0.025 + 1e-9, (seed, door)


def test_a_wall_exactly_as_long_as_the_widest_door_and_its_margins_gets_it_centred():
    """y in [0.15, 1.75] at x = 4 is 1.6 m, a 1.1 m door plus two 0.25 m margins: in floats the
    centre's range is empty by one step (generate_house(208) raised numpy's "high - low < 0"), and
    the door goes in the middle, y = 0.95."""
    rooms = [_room(0, "bedroom", Rect(0, 0, 4, 1.75)), _room(1, "office", Rect(4, 0.15, 8, 4.15))]
    (door,) = place_doors(np.random.default_rng(1), rooms, {0: 0, 1: 1}, HouseConfig())
    assert (door.width_m, door.center) == (1.1, (4.0, 0.95))


def test_a_bathroom_gets_no_extra_door():
    """Bedroom and bathroom side by side under a corridor, p_extra_door = 1: the spanning tree
    joins both to the corridor (corridor joins are preferred); the bedroom-bathroom wall would
    get an extra door, but a bathroom never does. With an office instead, it does."""
    cfg = HouseConfig(p_extra_door=1.0)
    for other, n_doors in (("bathroom", 2), ("office", 3)):
        rooms = [_room(0, "bedroom", Rect(0, 0, 4, 4)), _room(1, other, Rect(4, 0, 8, 4)),
                 _room(2, "hallway", Rect(0, 4, 8, 5.6))]
        for seed in range(5):
            doors = place_doors(np.random.default_rng(seed), rooms, {0: 0, 1: 1, 2: 2}, cfg)
            assert len(doors) == n_doors, (other, seed, doors)
            assert sum(2 in d.rooms for d in doors) == 2  # both rooms open onto the corridor


def test_doors_connect_needs_every_region_joined():
    rooms = _two_rooms() + [_room(2, "hallway", Rect(0, 4, 8, 5.6))]
    region_of = {0: 0, 1: 1, 2: 2}
    d01 = Door(0, (4.0, 2.0), 1.0, "y", (0, 1))
    d02 = Door(1, (2.0, 4.0), 1.0, "x", (0, 2))
    assert not doors_connect(rooms, [], region_of)
    assert not doors_connect(rooms, [d01], region_of)  # the corridor is cut off
    assert doors_connect(rooms, [d01, d02], region_of)
