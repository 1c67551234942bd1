import math

import numpy as np
import pytest

from dgnav.errors import ConfigError
from dgnav.sim import semantics
from dgnav.sim.floorplan import generate_house
from dgnav.sim.navmesh import NavMesh
from dgnav.sim.world import World, WorldConfig
from tests.conftest import make_box_object, make_scene


@pytest.fixture(scope="module")
def room_world():
    # A 6 x 4 m room (outer walls 5 cm thick inside the bounds) with a box at (1.5, 3.3).
    scene = make_scene(objects=[make_box_object(0, (1.5, 3.3), half=(0.2, 0.2, 0.6))])
    world = World(scene, WorldConfig(resolution_px=65))
    yield world
    world.close()


def test_depth_of_a_wall_at_known_distance(room_world):
    # Facing +x from x = 2.0: the wall's inner face is at x = 5.95.
    views = room_world.render_view((2.0, 2.0), 0.0)
    centre = views.depth[0, 32, 32]
    assert centre == pytest.approx(3.95, abs=0.02)
    assert views.category[0, 32, 32] == semantics.CATEGORY_ID["wall"]
    # z-depth: the same along the image row (a plane perpendicular to the optical axis).
    assert np.allclose(views.depth[0, 32, 22:43], 3.95, atol=0.02)


def test_view_order_and_semantics(room_world):
    pano = room_world.render_panorama((2.0, 2.0), 0.0)
    assert pano.rgb.shape == (12, 65, 65, 3) and pano.rgb.dtype == np.uint8
    assert pano.depth.dtype == np.float32 and not np.isnan(pano.depth).any()
    assert pano.category.shape == (12, 65, 65)
    # The box at (1.5, 3.3) is up and to the left (about 111 deg): views 3 and 4, not 9.
    cabinet = semantics.CATEGORY_ID["cabinet"]
    hits = [(pano.category[k] == cabinet).sum() for k in range(12)]
    assert hits[3] + hits[4] > 50 and hits[9] == 0
    assert set(np.unique(pano.instance[pano.category == cabinet])) == {1}
    assert np.allclose(pano.headings_rad[:4], [0, math.pi / 6, math.pi / 3, math.pi / 2])
    # Up is ceiling, down is floor.
    assert pano.category[0, 0, 32] == semantics.CATEGORY_ID["ceiling"]
    assert pano.category[0, 64, 32] == semantics.CATEGORY_ID["floor"]


def test_same_seed_gives_identical_depth():
    spec = generate_house(11)
    nav = NavMesh.from_scene(spec)
    xy = nav.sample_navigable(np.random.default_rng(0))[0]
    with World(spec) as a, World(generate_house(11)) as b:
        pa, pb = a.render_panorama(xy, 0.7), b.render_panorama(xy, 0.7)
    assert np.array_equal(pa.depth, pb.depth) and np.array_equal(pa.rgb, pb.rgb)
    assert np.array_equal(pa.category, pb.category)


def test_agent_collision(room_world):
    assert not room_world.agent_collides((3.0, 2.0))
    assert room_world.agent_collides((0.1, 2.0))  # overlaps the outer wall
    assert room_world.agent_collides((1.5, 3.05))  # overlaps the box by 5 cm
    assert not room_world.agent_collides((1.5, 2.7))  # 0.4 m from the box face


def test_navigable_points_never_collide():
    spec = generate_house(4)
    nav = NavMesh.from_scene(spec)
    rng = np.random.default_rng(1)
    pts = nav.sample_navigable(rng, 1500) + rng.uniform(-0.025, 0.025, size=(1500, 2))  # anywhere in the cell
    with World(spec) as world:
        assert not any(world.agent_collides(q) for q in pts)


def test_world_config_validation():
    with pytest.raises(ConfigError, match="resolution_px"):
        WorldConfig(resolution_px=4)
    with pytest.raises(ConfigError, match="near_m"):
        WorldConfig(near_m=60.0)


def test_near_plane_must_be_strictly_below_the_agent_radius():
    with pytest.raises(ConfigError, match="near_m"):
        WorldConfig(near_m=0.1, agent_radius_m=0.1)


def test_agent_collides_within_the_margin(room_world):
    """The box face is at y = 3.1; an agent (r = 0.1 m) at y = 2.85 is 0.15 m clear of it: it
    collides with a 0.2 m margin, not with 0.1 m or none."""
    assert not room_world.agent_collides((1.5, 2.85))
    assert not room_world.agent_collides((1.5, 2.85), margin_m=0.1)
    assert room_world.agent_collides((1.5, 2.85), margin_m=0.2)


def test_an_off_centre_part_turns_with_its_object():
    """A part 0.6 m along the object's local +x, object at (3, 2) turned +90 deg (counter-clockwise):
    the part stands at (3, 2.6), not (3, 1.4), as the navmesh has it."""
    from dgnav.sim.scene_spec import Part, SceneObject

    part = Part("box", (0.6, 0.0, 0.5), (0.2, 0.2, 0.5), (0.8, 0.1, 0.1))
    obj = SceneObject(0, "cabinet", "red", (3.0, 2.0), math.pi / 2, 0, (part,))
    scene = make_scene(objects=[obj])
    nav = NavMesh.from_scene(scene)
    with World(scene, WorldConfig(resolution_px=16)) as world:
        assert world.agent_collides((3.0, 2.6)) and not nav.is_navigable((3.0, 2.6))
        assert not world.agent_collides((3.0, 1.4)) and nav.is_navigable((3.0, 1.4))


def test_pixels_with_no_hit_read_far_and_void(room_world, monkeypatch):
    """A depth buffer of NaN (and segmentation -1: no body) reads as far_m and category/instance 0."""
    n = room_world.config.resolution_px
    monkeypatch.setattr(room_world, "camera_image", lambda view: (
        np.zeros((n, n, 4), np.uint8), np.full((n, n), np.nan, np.float32), np.full((n, n), -1, np.int32)))
    views = room_world.render_view((2.0, 2.0), 0.0)
    assert np.all(views.depth == room_world.config.far_m)
    assert not views.category.any() and not views.instance.any()
