import dataclasses

import numpy as np
import pytest

from dgnav.errors import ConfigError, SceneError
from dgnav.sim import semantics
from dgnav.sim.floorplan import HouseConfig, generate_house, house_summary
from dgnav.sim.navmesh import NavMesh
from dgnav.sim.scene_spec import SceneSpec


@pytest.fixture(scope="module")
def houses():
    return [generate_house(seed) for seed in range(12)]


def test_same_seed_gives_byte_identical_json():
    assert generate_house(5).to_json() == generate_house(5).to_json()
    assert generate_house(5).to_json() != generate_house(6).to_json()


def test_json_round_trip_is_exact(houses):
    for spec in houses[:4]:
        text = spec.to_json()
        back = SceneSpec.from_json(text)
        assert back == spec
        assert back.to_json() == text


def test_house_sizes_and_contents(houses):
    for spec in houses:
        assert 8.0 <= spec.width_m <= 30.0 and 8.0 <= spec.depth_m <= 30.0
        assert spec.doors, spec.scene_id
        assert spec.objects, spec.scene_id
        for room in spec.rooms:
            r = room.rect
            assert 0 <= r.x0 < r.x1 <= spec.width_m and 0 <= r.y0 < r.y1 <= spec.depth_m
            assert room.room_type in semantics.ROOM_TYPES
        for obj in spec.objects:
            assert obj.category in semantics.OBJECT_CATEGORIES
            assert obj.color in semantics.COLORS
            assert spec.room(obj.room_id).rect.contains(obj.position)


def test_rooms_do_not_overlap(houses):
    for spec in houses:
        rooms = [r.rect for r in spec.rooms if r.room_type != "hallway"]
        for i, a in enumerate(rooms):
            for b in rooms[i + 1:]:
                overlap_x = min(a.x1, b.x1) - max(a.x0, b.x0)
                overlap_y = min(a.y1, b.y1) - max(a.y0, b.y0)
                assert overlap_x <= 1e-9 or overlap_y <= 1e-9


def test_variety_across_seeds(houses):
    summary = house_summary(houses)
    assert len(summary["room types"]) >= 7
    assert {"L", "T"} <= set(summary["junctions"])
    assert len(summary["categories"]) >= 12
    assert len(summary["colors"]) >= 8
    # The same category appears in several colours, so colour words matter.
    by_category = {}
    for spec in houses:
        for obj in spec.objects:
            by_category.setdefault(obj.category, set()).add(obj.color)
    assert sum(len(c) >= 3 for c in by_category.values()) >= 8


@pytest.mark.slow
def test_hundred_consecutive_seeds_are_connected():
    specs = [generate_house(seed) for seed in range(100)]
    for spec in specs:
        assert NavMesh.from_scene(spec).num_components == 1, spec.scene_id
    summary = house_summary(specs)
    assert set(semantics.ROOM_TYPES) <= set(summary["room types"])
    assert {"L", "T", "X"} <= set(summary["junctions"])
    assert set(semantics.OBJECT_CATEGORIES) <= set(summary["categories"])
    assert {"door", "opening"} <= set(summary["doors"])


def test_config_validation():
    with pytest.raises(ConfigError, match="p_hall"):
        HouseConfig(p_hall=1.5)
    with pytest.raises(ConfigError, match="side_min_m"):
        HouseConfig(side_min_m=20.0, side_max_m=10.0)
    with pytest.raises(ConfigError, match="door_height_m"):
        HouseConfig(door_height_m=3.0)


def test_impossible_config_gives_scene_error():
    # Rooms can never be connected if door gaps need more wall than any shared segment has.
    cfg = HouseConfig(side_min_m=8.0, side_max_m=8.0, door_margin_m=5.0, max_attempts=2)
    with pytest.raises(SceneError, match="seed 3"):
        generate_house(3, cfg)


def test_from_json_rejects_garbage():
    with pytest.raises(SceneError):
        SceneSpec.from_json("{not json")
    spec = generate_house(1)
    data = spec.to_json().replace('"width_m"', '"widthm"')
    with pytest.raises(SceneError, match="width_m"):
        SceneSpec.from_json(data)


def test_config_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        HouseConfig().p_hall = 0.1


def test_junctions_and_door_centres_are_navigable(houses):
    for spec in houses:
        nav = NavMesh.from_scene(spec)
        for junction in spec.junctions:
            assert nav.is_navigable(junction.position), (spec.scene_id, junction)
        for door in spec.doors:
            assert nav.is_navigable(door.center), (spec.scene_id, door)


def test_determinism_does_not_depend_on_hash_seed():
    import subprocess
    import sys

    code = ("import hashlib; from dgnav.sim.floorplan import generate_house; "
            "from dgnav.sim.navmesh import NavMesh; from dgnav.sim.navgraph import build_navgraph; "
            "s = generate_house(13); g = build_navgraph(s, NavMesh.from_scene(s)); "
            "print(hashlib.sha256((s.to_json() + g.to_json()).encode()).hexdigest())")
    outs = {subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                           env={"PYTHONHASHSEED": seed, "PATH": ""}).stdout for seed in ("0", "12345")}
    assert len(outs) == 1


def test_hand_built_spec_json_is_exact_with_int_coordinates():
    from tests.conftest import make_scene

    spec = make_scene(width=6, depth=4)
    assert SceneSpec.from_json(spec.to_json()).to_json() == spec.to_json()


def test_from_json_rejects_unknown_category_and_shape():
    spec = generate_house(1)
    cat = spec.objects[0].category
    with pytest.raises(SceneError, match="unknown category"):
        SceneSpec.from_json(spec.to_json().replace(f'"category":"{cat}"', '"category":"spaceship"', 1))
    with pytest.raises(SceneError, match="shape"):
        SceneSpec.from_json(spec.to_json().replace('"shape":"box"', '"shape":"cone"', 1))


def test_bad_seed():
    with pytest.raises(ConfigError, match="seed"):
        generate_house(-1)
    with pytest.raises(ConfigError, match="seed"):
        generate_house(1.7)


def test_config_bounds_are_inclusive_where_they_should_be():
    """Probabilities may be exactly 0 or 1; lengths must be > 0 (0 is refused); door height must
    be strictly below the wall height; at least one attempt; min_cell_m leaves a room of
    min_room_side_m between two corridors of the widest width (2.4 + 1.8 = 4.2 m)."""
    HouseConfig(p_hall=1.0, p_stub=0.0, p_extra_door=1.0)
    with pytest.raises(ConfigError, match="wall_thickness_m"):
        HouseConfig(wall_thickness_m=0.0)
    with pytest.raises(ConfigError, match="door_height_m"):
        HouseConfig(door_height_m=2.6, wall_height_m=2.6)
    with pytest.raises(ConfigError, match="max_attempts"):
        HouseConfig(max_attempts=0)
    assert HouseConfig().min_cell_m == pytest.approx(4.2)
    assert HouseConfig(corridor_width_min_m=1.0, corridor_width_max_m=1.5).min_cell_m == pytest.approx(3.9)


def test_a_bool_seed_is_refused():
    with pytest.raises(ConfigError, match="seed"):
        generate_house(True)


def test_room_types_by_size():
    """Largest non-hall block: living room; smallest (if <= 12 m2, with two more left): bathroom;
    the next largest: kitchen; halls stay halls."""
    from dgnav.sim.floorplan import _assign_types
    from dgnav.sim.scene_spec import Rect

    rects = [Rect(0, 0, 4, 5), Rect(0, 0, 5, 6), Rect(0, 0, 2, 5), Rect(0, 0, 3, 5), Rect(0, 0, 6, 6)]
    types = _assign_types(np.random.default_rng(0), rects, {4})  # areas 20, 30, 10, 15, (36: a hall)
    assert types[:3] == ["kitchen", "living room", "bathroom"] and types[4] == "hall"
    assert types[3] in ("bedroom", "office", "dining room", "kitchen")
    big = [Rect(0, 0, 4, 5), Rect(0, 0, 5, 6), Rect(0, 0, 5, 5)]  # 20, 30, 25 m2: none small enough
    for seed in range(10):
        types = _assign_types(np.random.default_rng(seed), big, set())
        assert types[1] == "living room" and types[2] == "kitchen" and "bathroom" not in types


def test_rooms_and_corridor_pieces_tile_the_whole_floor(houses):
    """Every point of the house lies in a room or corridor piece: blocks are shrunk by exactly
    half a corridor width where a corridor runs, so nothing is left between them."""
    for spec in houses[:3]:
        x, y = np.meshgrid(np.arange(0.05, spec.width_m, 0.1), np.arange(0.05, spec.depth_m, 0.1))
        covered = np.zeros(x.shape, bool)
        for room in spec.rooms:
            r = room.rect
            covered |= (x >= r.x0 - 1e-9) & (x <= r.x1 + 1e-9) & (y >= r.y0 - 1e-9) & (y <= r.y1 + 1e-9)
        assert covered.all(), (spec.scene_id, x[~covered][:3], y[~covered][:3])
