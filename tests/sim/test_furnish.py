"""Furniture placement rules on a hand-built room, and the object frame of the part builders."""

import math

import numpy as np
import pytest

from dgnav.errors import ConfigError
from dgnav.sim.furnish import FurnishConfig, _chairs_around, _make, _propose, _RoomFurnisher
from dgnav.sim.furniture import CATEGORY_SPECS
from dgnav.sim.occupancy import object_aabb
from dgnav.sim.scene_spec import Door, Rect, Room, SceneSpec
from tests.conftest import make_box_object

GREY = (0.5, 0.5, 0.5)


def _spec(size=4.0, doors=()):
    """One size x size bedroom with 0.1 m walls (interior [0.05, size - 0.05]^2)."""
    room = Room(0, "bedroom", Rect(0, 0, size, size), GREY, GREY)
    return SceneSpec("furnish_room", 0, 0, 2, size, size, 2.6, 0.1, (room,), (), tuple(doors), (), ())


def _forward(obj):
    """World direction of an object's local +y (its front)."""
    return np.array([-math.sin(obj.yaw_rad), math.cos(obj.yaw_rad)])


def test_furnish_config_refuses_a_zero_agent_radius():
    with pytest.raises(ConfigError, match="agent_radius_m"):
        FurnishConfig(agent_radius_m=0.0)


def test_door_zones_extend_into_the_room_on_every_wall():
    """A 1 m door: its zone is the gap widened by 0.15 m a side and 1 m deep, on the room's side
    of the wall whichever wall it is in; the both-sides zone is 0.4 m each way, not widened."""
    doors = [Door(0, (2.0, 4.0), 1.0, "x", (0, 1)), Door(1, (2.0, 0.0), 1.0, "x", (0, 1)),
             Door(2, (4.0, 2.0), 1.0, "y", (0, 1)), Door(3, (0.0, 2.0), 1.0, "y", (0, 1))]
    spec = _spec(doors=doors)
    f = _RoomFurnisher(spec, spec.rooms[0], FurnishConfig())
    assert f.door_zones == [Rect(1.35, 3.0, 2.65, 4.0), Rect(1.35, 0.0, 2.65, 1.0),
                            Rect(3.0, 1.35, 4.0, 2.65), Rect(0.0, 1.35, 1.0, 2.65)]
    assert f._door_zone(doors[0], 0.4, both_sides=True) == Rect(1.5, 3.6, 2.5, 4.4)


def test_fits_keeps_objects_inside_the_walls_apart_and_out_of_door_zones():
    spec = _spec(doors=[Door(0, (2.0, 4.0), 1.0, "x", (0, 1))])
    f = _RoomFurnisher(spec, spec.rooms[0], FurnishConfig())
    box = make_box_object(0, (1.0, 1.0), half=(0.3, 0.3, 0.5))  # AABB [0.7, 1.3]^2
    assert f.fits(box)
    assert not f.fits(make_box_object(1, (0.33, 1.0)))  # x0 = 0.03: inside the wall slab (interior from 0.05)
    assert f.fits(make_box_object(1, (0.36, 1.0)))
    assert not f.fits(make_box_object(1, (3.68, 1.0)))  # x1 = 3.98 > 3.95
    assert not f.fits(make_box_object(1, (2.0, 3.3)))  # reaches into the door's approach zone (y >= 3)
    f.objects.append(box)
    assert not f.fits(make_box_object(1, (1.63, 1.0)))  # 3 cm from the box: closer than object_gap_m
    assert f.fits(make_box_object(1, (1.7, 1.0)))  # 10 cm away


def test_wall_objects_back_onto_a_wall_and_face_into_the_room():
    """A sofa's back (local -y) is against the wall it is placed at (5 mm gap) and its front
    points into the room."""
    spec = _spec()
    f = _RoomFurnisher(spec, spec.rooms[0], FurnishConfig())
    inner = f.placement_area
    for seed in range(12):
        sofa = _propose(np.random.default_rng(seed), "sofa", f, 0)
        fwd = _forward(sofa)
        assert np.dot(fwd, np.subtract((2.0, 2.0), sofa.position)) > 0, seed
        box = object_aabb(sofa)
        back = {(0, 1): box.y0 - inner.y0, (0, -1): inner.y1 - box.y1,
                (1, 0): box.x0 - inner.x0, (-1, 0): inner.x1 - box.x1}[tuple(np.round(fwd).astype(int))]
        assert back == pytest.approx(0.005, abs=0.002), seed


def test_chairs_face_the_table():
    """Chairs around a table at the room centre: each chair's front (local +y) points at the table."""
    spec = _spec(size=5.0)
    above = 0
    for seed in range(4):
        f = _RoomFurnisher(spec, spec.rooms[0], FurnishConfig())
        rng = np.random.default_rng(seed)
        table = _make(rng, "table", 0, 0, (2.5, 2.5), 0.0)
        f.objects.append(table)
        for chair in _chairs_around(rng, table, f, 1):
            to_table = np.subtract(table.position, chair.position)
            assert np.dot(_forward(chair), to_table) > 0, (seed, chair)  # faces the table, not away
            above += chair.position[1] > 2.5 + 0.3
    assert above >= 2  # seats on the table's far (+y) side were tried and kept


@pytest.mark.parametrize("category", sorted(CATEGORY_SPECS))
def test_every_object_stands_on_the_floor(category):
    """Parts are built from z0 up: the lowest part touches the floor (z = 0), none is below it."""
    parts = CATEGORY_SPECS[category].build(np.random.default_rng(3), GREY)
    bottoms = [p.center[2] - p.half_extents[2] for p in parts]
    assert min(bottoms) == pytest.approx(0.0, abs=1e-9) and all(b >= -1e-9 for b in bottoms)


@pytest.mark.parametrize("category", ["sofa", "chair", "bed"])
def test_backrests_are_at_local_minus_y(category):
    """The object frame: front faces +y, back at -y; the tallest part (backrest, headboard) is behind."""
    parts = CATEGORY_SPECS[category].build(np.random.default_rng(0), GREY)
    tallest = max(parts, key=lambda p: p.center[2] + p.half_extents[2])
    assert tallest.center[1] < 0
