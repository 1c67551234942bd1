import math

import numpy as np
import pytest

from dgnav.agent.teacher import GeodesicTeacher
from dgnav.errors import ConfigError
from dgnav.model.batch import StepRecord
from dgnav.sim.navmesh import NavMesh
from dgnav.train.goal_distances import attach_goal_distances, ghost_goal_distances
from tests.conftest import make_scene
from tests.train.test_planner_training import rollouts  # noqa: F401 (fixture)


def test_distances_are_geodesic_from_the_ghosts_world_positions():
    """Agent at (1, 2) facing +y: a ghost 1.5 m ahead is at (1, 3.5), one 2 m to its right at (3, 2)."""
    nav = NavMesh.from_scene(make_scene())  # 6 x 4 m, empty: geodesic = Euclidean
    pos = np.zeros((4, 7), np.float32)  # STOP, one visited node (here), two ghosts
    pos[2, :2], pos[2, 4] = (0.0, 1.0), 1.5 / 30  # bearing 0 (ahead), 1.5 m
    pos[3, :2], pos[3, 4] = (-1.0, 0.0), 2.0 / 30  # bearing -90 deg (right), 2 m
    record = StepRecord(1, [0, 1], [[0], [3]], pos, np.zeros((4, 4), np.float32), label=3, position_xy=(1.0, 2.0))
    goal = (5.0, 2.0)
    d = ghost_goal_distances(GeodesicTeacher(nav, goal), record, math.pi / 2)
    assert d.dtype == np.float32 and d.shape == (2,)
    assert d[0] == pytest.approx(math.hypot(4.0, 1.5), abs=0.05)  # from (1, 3.5)
    assert d[1] == pytest.approx(2.0, abs=0.05)  # from (3, 2)


def test_the_nearest_ghost_is_the_recorded_teachers_choice(rollouts):  # noqa: F811
    data, _ = rollouts
    nav = NavMesh.from_scene(make_scene())
    checked = 0
    for r in data:
        teacher = GeodesicTeacher(nav, r["goal_xy"])
        for rec in r["records"]:
            if rec.label <= 0:
                continue
            d = ghost_goal_distances(teacher, rec, rec.heading_rad)
            assert 1 + rec.num_visited + int(np.argmin(d)) == rec.label
            checked += 1
    assert checked > 5


def test_attach_refuses_a_teacher_without_a_goal():
    with pytest.raises(ConfigError, match="R2R_CE"):
        attach_goal_distances(None, "RxR_CE", [])
