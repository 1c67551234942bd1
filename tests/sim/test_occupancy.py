"""Occupancy grids: cell indexing, rectangle and object rasterising, on hand-worked grids."""

import math

import numpy as np
import pytest

from dgnav.sim.occupancy import Grid, object_aabb
from dgnav.sim.scene_spec import Part, Rect, SceneObject


def _object(parts, xy=(1.0, 1.0), yaw=0.0):
    return SceneObject(0, "table", "red", xy, yaw, 0, tuple(parts))


def test_covering_rounds_the_cell_count_up_but_not_for_an_exact_multiple():
    assert Grid.covering(Rect(0.0, 0.0, 1.02, 0.5), 0.1).shape == (11, 5)
    assert Grid.covering(Rect(0.0, 0.0, 1.0, 0.5), 0.1).shape == (10, 5)


def test_cell_of_floors_so_points_below_the_origin_are_outside():
    g = Grid(0.0, 0.0, 0.1, 5, 5)
    i, j = g.cell_of(np.array([[-0.05, 0.25], [0.05, 0.25], [0.49, -0.01]]))
    assert i.tolist() == [-1, 0, 4] and j.tolist() == [2, 2, -1]
    assert g.inside(i, j).tolist() == [False, True, False]


def test_fill_rect_sets_the_cells_overlapping_the_rect_interior():
    g = Grid(0.0, 0.0, 0.1, 5, 5)
    mask = np.zeros(g.shape, bool)
    g.fill_rect(mask, Rect(0.12, 0.12, 0.28, 0.28))  # inside cells 1 and 2 of each axis
    assert np.argwhere(mask).tolist() == [[1, 1], [1, 2], [2, 1], [2, 2]]
    mask[:] = False
    g.fill_rect(mask, Rect(0.1, 0.1, 0.3, 0.3))  # on cell edges: cells 0 and 3 only touch it
    assert np.argwhere(mask).tolist() == [[1, 1], [1, 2], [2, 1], [2, 2]]


def test_a_turned_box_is_rasterised_along_its_own_axis():
    """A 2 m x 0.1 m box at (1.5, 1.5) turned +30 deg lies along (cos 30, sin 30): the cell
    0.8 m along that direction is set, its mirror 0.8 m along (cos 30, -sin 30) is not."""
    g = Grid(0.0, 0.0, 0.05, 60, 60)
    mask = np.zeros(g.shape, bool)
    box = Part("box", (0.0, 0.0, 0.5), (1.0, 0.05, 0.5), (0.5, 0.5, 0.5))
    g.fill_object(mask, _object([box], (1.5, 1.5), math.radians(30)))
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    on, off = g.cell_of(np.array([[1.5 + 0.8 * c, 1.5 + 0.8 * s], [1.5 + 0.8 * c, 1.5 - 0.8 * s]]))
    assert mask[on[0], off[0]] and not mask[on[1], off[1]]


@pytest.mark.parametrize("yaw_deg", [0.0, 30.0, 45.0, 90.0])
def test_fill_object_covers_every_point_of_every_part_footprint(yaw_deg):
    """Conservative rasterising: any point of a part's footprint (a turned box or a disc) lies
    in a set cell, also where a footprint only clips a cell's corner."""
    g = Grid(0.0, 0.0, 0.1, 40, 40)
    parts = [Part("box", (0.3, 0.1, 0.4), (0.33, 0.17, 0.4), (0.5, 0.5, 0.5)),
             Part("cylinder", (-0.45, -0.2, 0.5), (0.13, 0.13, 0.5), (0.5, 0.5, 0.5))]
    obj = _object(parts, (2.0, 2.0), math.radians(yaw_deg))
    mask = np.zeros(g.shape, bool)
    g.fill_object(mask, obj)
    rng = np.random.default_rng(0)
    c, s = math.cos(obj.yaw_rad), math.sin(obj.yaw_rad)
    for part, (wx, wy, _) in obj.world_parts():
        hx, hy, _ = part.half_extents
        if part.shape == "box":
            local = rng.uniform(-1, 1, (4000, 2)) * (hx, hy)
        else:
            r, a = hx * np.sqrt(rng.random(4000)), rng.uniform(0, 2 * math.pi, 4000)
            local = np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
        world = np.stack([wx + c * local[:, 0] - s * local[:, 1], wy + s * local[:, 0] + c * local[:, 1]], axis=1)
        i, j = g.cell_of(world)
        assert mask[i, j].all(), (part.shape, world[~mask[i, j]][:3])
    assert object_aabb(obj).x0 >= 0.0 and mask.sum() < 60  # and it is not the whole grid
