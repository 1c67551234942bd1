import math

import numpy as np
import pytest

from dgnav.errors import ConfigError, SceneError
from dgnav.sim.navmesh import NavMesh
from tests.conftest import make_box_object, make_scene


def test_geodesic_equals_straight_line_in_empty_room(empty_room):
    nav = NavMesh.from_scene(empty_room)
    rng = np.random.default_rng(0)
    pts = nav.sample_navigable(rng, 40)
    for a, b in zip(pts[::2], pts[1::2]):
        assert nav.geodesic_distance(a, b) == pytest.approx(np.linalg.norm(a - b), abs=1e-9)


def test_distance_field_is_euclidean_in_empty_room(empty_room):
    nav = NavMesh.from_scene(empty_room)
    goal = np.array([1.0, 1.0])
    field = nav.distance_field(goal)
    i, j = np.nonzero(nav.navigable)
    centres = nav.grid.centers(i, j)
    goal_centre = nav.grid.centers(*nav.grid.cell_of(goal))
    euclid = np.linalg.norm(centres - goal_centre, axis=1)
    err = field[i, j] - euclid
    assert np.max(np.abs(err)) < 0.01 * euclid.max() + 0.02


def test_geodesic_goes_around_a_wall(room_with_wall):
    nav = NavMesh.from_scene(room_with_wall)
    a, b = np.array([2.0, 1.0]), np.array([4.0, 1.0])
    d = nav.geodesic_distance(a, b)
    # The path must pass above the wall end (3.0, 3.0) at the agent's clearance (0.1 m radius
    # plus at most 1.5 grid cells), around a 0.1 m thick wall.
    low = 2 * np.linalg.norm(np.array([2.95, 3.1]) - a) + 0.1
    high = 2 * np.linalg.norm(np.array([2.9, 3.2]) - a) + 0.2
    assert low <= d <= high
    path = nav.shortest_path(a, b)
    assert np.allclose(path[0], a) and np.allclose(path[-1], b)
    assert all(nav.segment_navigable(p, q) for p, q in zip(path[:-1], path[1:]))
    assert np.linalg.norm(np.diff(path, axis=0), axis=1).sum() == pytest.approx(d)
    # The fast-marching field agrees to within a few per cent.
    i, j = nav.grid.cell_of(a)
    assert nav.distance_field(b)[i, j] == pytest.approx(d, rel=0.04)


def test_unreachable_is_inf(split_room):
    nav = NavMesh.from_scene(split_room)
    assert nav.num_components == 2
    a, b = np.array([1.0, 2.0]), np.array([5.0, 2.0])
    assert nav.geodesic_distance(a, b) == math.inf
    with pytest.raises(SceneError, match="no path"):
        nav.shortest_path(a, b)


def test_non_navigable_points(empty_room):
    nav = NavMesh.from_scene(empty_room)
    assert not nav.is_navigable((0.05, 2.0))  # inside the outer wall's reach
    assert not nav.is_navigable((-1.0, 2.0))  # outside the house
    assert nav.geodesic_distance((0.05, 2.0), (3.0, 2.0)) == math.inf
    with pytest.raises(SceneError, match="not navigable"):
        nav.distance_field((0.05, 2.0))


def test_navigable_keeps_agent_radius_from_obstacles():
    scene = make_scene(objects=[make_box_object(0, (3.0, 2.0))])
    nav = NavMesh.from_scene(scene, agent_radius_m=0.1)
    assert not nav.is_navigable((3.0, 2.0))
    assert not nav.is_navigable((3.35, 2.0))  # 5 cm from the box face
    assert nav.is_navigable((3.5, 2.0))
    bigger = NavMesh.from_scene(scene, agent_radius_m=0.3)
    assert not bigger.is_navigable((3.5, 2.0))


def test_snap(empty_room):
    nav = NavMesh.from_scene(empty_room)
    snapped = nav.snap((0.06, 2.0), max_dist_m=0.5)
    assert snapped is not None and nav.is_navigable(snapped)
    assert nav.snap((-3.0, 2.0), max_dist_m=0.2) is None


def test_config_errors(empty_room):
    with pytest.raises(ConfigError, match="cell_m"):
        NavMesh.from_scene(empty_room, cell_m=0.1)
    with pytest.raises(ConfigError, match="agent_radius_m"):
        NavMesh.from_scene(empty_room, agent_radius_m=0.0)


def test_shortest_path_segments_are_navigable_everywhere():
    from dgnav.sim.floorplan import generate_house

    nav = NavMesh.from_scene(generate_house(21))
    pts = nav.sample_navigable(np.random.default_rng(3), 16)
    t = np.linspace(0, 1, 3000)[:, None]
    for a, b in zip(pts[::2], pts[1::2]):
        path = nav.shortest_path(a, b)
        for p, q in zip(path[:-1], path[1:]):
            assert nav.navigable_many(p + t * (q - p)).all()  # dense, independent of the exact check


def test_segment_navigable_known_cells():
    """A 5 x 5 grid of 1 m cells where only the centre cell (2, 2) is not navigable."""
    from dgnav.sim.occupancy import Grid

    occupied = np.zeros((5, 5), bool)
    occupied[2, 2] = True
    nav = NavMesh("grid", Grid(0.0, 0.0, 1.0, 5, 5), occupied, 0.0)
    nav.navigable = ~occupied  # no erosion margin, so the answers can be read off the grid
    assert not nav.segment_navigable((0.5, 0.5), (4.5, 4.5))  # the diagonal through the centre
    assert not nav.segment_navigable((0.5, 2.5), (4.5, 2.5))  # the centre row
    assert nav.segment_navigable((0.5, 1.5), (4.5, 1.5))  # the row below
    assert nav.segment_navigable((1.5, 2.5), (2.5, 3.5))  # touches the blocked cell's corner only
    assert not nav.segment_navigable((1.5, 2.5), (2.6, 3.5))  # cuts into it
    assert nav.segment_navigable((0.5, 0.5), (0.5, 0.5))  # a point
    assert not nav.segment_navigable((4.5, 4.5), (5.5, 4.5))  # leaves the grid
    assert not nav.segment_navigable((2.5, 2.5), (2.5, 2.5))  # a blocked point


def hand_grid(blocked_cells) -> NavMesh:
    """A 5 x 5 grid of 1 m cells, blocked where listed, with no erosion margin (answers read off the grid)."""
    from dgnav.sim.occupancy import Grid, label_components

    occupied = np.zeros((5, 5), bool)
    for cell in blocked_cells:
        occupied[cell] = True
    nav = NavMesh("grid", Grid(0.0, 0.0, 1.0, 5, 5), occupied, 0.0)
    nav.navigable = ~occupied
    nav.labels, nav.num_components = label_components(nav.navigable)  # of the replaced mask
    return nav


def test_distance_to_goal_adds_the_offset_from_the_cell_centre_to_the_field():
    """Without a line of sight, distance_to_goal is the field at the point's cell (a value for the cell
    centre) plus the point's distance from that centre: two points of one cell differ by exactly that."""
    nav = hand_grid([(2, 0), (2, 1), (2, 2), (2, 3)])  # a wall in column 2, open at the top row
    goal, centre, point = np.array([4.5, 0.5]), np.array([0.5, 0.5]), np.array([0.8, 0.3])
    assert not nav.segment_navigable(point, goal) and not nav.segment_navigable(centre, goal)
    at_centre, at_point = nav.distance_to_goal(centre, goal), nav.distance_to_goal(point, goal)
    assert math.isfinite(at_centre) and at_centre > 4.0  # round the wall's top end
    assert at_point - at_centre == pytest.approx(math.hypot(0.3, 0.2), abs=1e-9)


def test_snap_never_returns_a_centre_farther_than_max_dist():
    """The search box's corners lie farther than max_dist_m: a navigable centre there is not a snap."""
    nav = hand_grid([(i, j) for i in range(5) for j in range(5) if (i, j) != (4, 4)])  # only (4, 4) navigable
    assert nav.snap((3.0, 3.0), max_dist_m=1.0) is None  # (4.5, 4.5) lies 2.12 m away, in the box's corner
    assert np.allclose(nav.snap((3.0, 3.0), max_dist_m=2.2), [4.5, 4.5])


def test_component_of_a_point_off_the_grid_is_zero():
    nav = hand_grid([])
    assert nav.component_of((0.5, 0.5)) == 1
    assert nav.component_of((-1.0, -1.0)) == 0 and nav.component_of((5.5, 2.5)) == 0


def test_with_margin_widens_the_agent():
    """with_margin(m) is the navmesh of an agent m wider: a point 0.3 m from the wall face is navigable
    for a 0.1 m agent, not for a 0.4 m one."""
    nav = NavMesh.from_scene(make_scene(), agent_radius_m=0.1)
    wider = nav.with_margin(0.3)
    assert wider.agent_radius_m == pytest.approx(0.4)
    assert nav.is_navigable((0.35, 2.0)) and not wider.is_navigable((0.35, 2.0))
    assert wider.is_navigable((0.6, 2.0))
