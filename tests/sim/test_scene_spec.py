"""The scene description's own rules (dgnav.sim.scene_spec) on hand-built parts with known answers."""

import math
from dataclasses import replace

import pytest

from dgnav.errors import SceneError
from dgnav.sim.scene_spec import Part, Rect, Room, SceneObject, find_room
from tests.conftest import GREY, make_scene


def test_a_rect_needs_a_positive_width_and_depth():
    """x1 > x0 and y1 > y0 strictly: a zero-width wall or room is a SceneError."""
    assert Rect(0, 0, 1, 2).area_m2 == 2.0
    for bad in ((0, 0, 0, 1), (0, 0, 1, 0), (1, 0, 0, 1)):
        with pytest.raises(SceneError, match="x1 > x0 and y1 > y0"):
            Rect(*bad)


def test_rect_contains_grows_with_a_positive_margin_and_shrinks_with_a_negative_one():
    """[x0 - m, x1 + m] x [y0 - m, y1 + m]: the boundary is inside at m = 0, outside at m < 0."""
    r = Rect(0, 0, 2, 1)
    assert r.contains((0.0, 0.5)) and r.contains((2.0, 1.0))  # the edges count
    assert not r.contains((0.0, 0.5), margin_m=-0.1) and r.contains((0.1, 0.5), margin_m=-0.1)
    assert r.contains((-0.05, 0.5), margin_m=0.1) and not r.contains((-0.05, 0.5))
    assert not r.contains((2.05, 0.5), margin_m=-0.1) and r.contains((2.05, 1.05), margin_m=0.1)


def test_world_parts_rotate_the_part_centres_by_the_yaw_counter_clockwise():
    """World centre = position + R(yaw) @ local (x, y); z is kept: at yaw 90 deg local +x points to world +y."""
    part = Part("box", (1.0, 0.0, 0.4), (0.1, 0.1, 0.1), GREY)
    side = Part("box", (0.0, 2.0, 0.2), (0.1, 0.1, 0.1), GREY)
    obj = SceneObject(0, "sofa", "red", (3.0, 1.0), math.pi / 2, 0, (part, side))
    (p0, w0), (p1, w1) = obj.world_parts()
    assert p0 is part and p1 is side
    assert w0 == pytest.approx((3.0, 2.0, 0.4))  # +x local -> +y world
    assert w1 == pytest.approx((1.0, 1.0, 0.2))  # +y local -> -x world
    assert SceneObject(1, "sofa", "red", (3.0, 1.0), 0.0, 0, (part,)).world_parts()[0][1] == (4.0, 1.0, 0.4)


def test_parts_need_positive_half_extents_and_a_known_shape():
    with pytest.raises(SceneError, match="half_extents must be positive"):
        Part("box", (0.0, 0.0, 0.1), (0.1, 0.0, 0.1), GREY)
    with pytest.raises(SceneError, match="shape"):
        Part("cone", (0.0, 0.0, 0.1), (0.1, 0.1, 0.1), GREY)


def test_a_scene_needs_positive_sizes_and_int_seeds():
    """width, depth, wall height and thickness > 0 (the message names the scene and field); a bool is no seed."""
    room = make_scene()
    for name in ("width_m", "depth_m", "wall_height_m", "wall_thickness_m"):
        with pytest.raises(SceneError, match=f"test_room: {name} must be positive"):
            replace(room, **{name: 0.0})
    assert replace(room, width_m=7).width_m == 7.0 and isinstance(replace(room, width_m=7).width_m, float)
    with pytest.raises(SceneError, match="int seed"):
        replace(make_scene(), seed=True)


def test_find_room_prefers_a_room_over_a_corridor_piece_that_also_holds_the_point():
    """The first non-hallway room containing the point, else the first hallway piece, else None."""
    hall = Room(0, "hallway", Rect(0, 0, 4, 1), GREY, GREY)
    hall2 = Room(1, "hallway", Rect(0, 0, 2, 1), GREY, GREY)
    kitchen = Room(2, "kitchen", Rect(1, 0, 3, 3), GREY, GREY)
    rooms = (hall, hall2, kitchen)
    assert find_room(rooms, (1.5, 0.5)) is kitchen  # listed after two corridor pieces that hold it too
    assert find_room(rooms, (0.5, 0.5)) is hall  # corridor pieces only: the first
    assert find_room(rooms, (3.5, 2.5)) is None
    assert find_room(rooms, (1.0, 2.0), margin_m=-0.1) is None  # on the kitchen's edge: not strictly inside


def test_room_by_id_is_a_scene_error_naming_the_scene_when_missing():
    spec = make_scene(scene_id="house_7")
    assert spec.room(0).room_type == "living room"
    with pytest.raises(SceneError, match="scene house_7: no room with id 5"):
        spec.room(5)
