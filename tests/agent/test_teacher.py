"""The geodesic and reference-path teachers on hand-made maps in a 6 x 4 m room (tests.conftest)."""

import math

import numpy as np

from dgnav.agent.teacher import GeodesicTeacher, ReferencePathTeacher, make_teacher
from dgnav.mapping.topo_graph import TopoGraph
from dgnav.sim.navmesh import NavMesh


def test_equally_near_ghosts_go_to_the_lowest_id(empty_room):
    """Two ghosts exactly 1 m from the goal (line of sight, so Euclidean): the lower id, whatever the order."""
    teacher = GeodesicTeacher(NavMesh.from_scene(empty_room), (3.0, 2.0))
    assert teacher.choose_among((1.0, 2.0), {5: (3.0, 3.0), 2: (3.0, 1.0)}) == 2
    assert teacher.choose_among((1.0, 2.0), {2: (3.0, 1.0), 5: (3.0, 3.0)}) == 2


def test_with_no_reachable_ghost_the_teacher_stops(split_room):
    """Every ghost lies beyond the dividing wall (geodesic inf): STOP, not an unreachable ghost."""
    teacher = GeodesicTeacher(NavMesh.from_scene(split_room), (0.5, 0.5))
    assert teacher.choose_among((2.5, 3.5), {0: (4.0, 2.0), 1: (5.0, 1.0)}) is None
    assert teacher.choose_among((2.5, 3.5), {0: (4.0, 2.0), 1: (2.0, 2.0)}) == 1


def test_a_ghost_off_the_navmesh_is_snapped_not_dropped(empty_room):
    """A ghost in the wall's clearance (x = 5.9) is measured from the nearest navigable cell within 0.5 m;
    one with none (outside the house) is never chosen."""
    teacher = GeodesicTeacher(NavMesh.from_scene(empty_room), (5.0, 2.0))
    assert not teacher.navmesh.is_navigable((5.9, 2.0))
    assert teacher.distance_m((5.9, 2.0)) < 1.0
    assert teacher.choose_among((1.0, 2.0), {0: (2.5, 2.0), 1: (5.9, 2.0)}) == 1
    assert teacher.distance_m((-2.0, 2.0)) == math.inf
    assert teacher.choose_among((1.0, 2.0), {0: (2.5, 2.0), 1: (-2.0, 2.0)}) == 0


def straight_reference():
    return np.array([[0.5, 2.0], [1.5, 2.0], [2.5, 2.0], [3.5, 2.0], [4.5, 2.0]])  # arc 0, 1, 2, 3, 4 m


def test_reference_progress_never_moves_backwards(empty_room):
    teacher = ReferencePathTeacher(NavMesh.from_scene(empty_room), (4.5, 2.0), straight_reference(), lookahead_m=1.5)
    assert np.allclose(teacher.subgoal((2.5, 2.1)), [4.5, 2.0]) and teacher.progress == 2  # 2 m + 1.5 -> the 4 m point
    teacher.subgoal((2.6, 2.0))  # nearest is still point 2: progress is an index into the whole path
    assert teacher.progress == 2
    teacher.subgoal((1.4, 2.0))  # back near point 1: progress stays
    assert teacher.progress == 2


def test_the_reference_teacher_does_not_stop_near_the_goal_early_on_the_path(empty_room):
    """A path that loops back to end 1.1 m from its start: at the start the goal is within the stop
    radius, but 6.5 m of path are left (more than the lookahead), so the teacher walks on."""
    nav = NavMesh.from_scene(empty_room)
    reference = np.array([[1.0, 2.0], [4.0, 2.0], [4.0, 3.0], [1.5, 3.0]])
    teacher = ReferencePathTeacher(nav, (1.5, 3.0), reference)
    g = TopoGraph()
    g.add_visited((1.0, 2.0))
    g.update(0, [(2.5, 2.0)], gamma_m=0.3)
    assert teacher.distance_m((1.0, 2.0)) < teacher.stop_radius_m
    assert teacher.choose(g, (1.0, 2.0)) == 0


def test_make_teacher_follows_the_reference_it_is_given(empty_room):
    class Ep:
        goal_xy = (4.5, 2.0)
        reference_path_xy = np.array([[0.5, 2.0], [4.5, 2.0]])

    nav = NavMesh.from_scene(empty_room)
    assert np.array_equal(make_teacher("ndtw", nav, Ep()).reference, Ep.reference_path_xy)
    dense = straight_reference()
    assert np.array_equal(make_teacher("ndtw", nav, Ep(), reference_xy=dense).reference, dense)
