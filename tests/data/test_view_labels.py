"""Per-view labels from hand-made segmentation buffers (no rendering): thresholds, colours, room."""

import dataclasses

import numpy as np
import pytest

from dgnav.data.view_labels import ViewDataConfig, view_labels
from dgnav.errors import ConfigError
from dgnav.sim import semantics
from dgnav.sim.scene_spec import Rect, Room
from dgnav.sim.world import Views
from tests.conftest import GREY, make_box_object, make_scene

CABINET, TV = semantics.CATEGORY_ID["cabinet"], semantics.CATEGORY_ID["tv"]


def _scene():
    """A 6 x 4 m living room whose right half (x >= 3) is an office; a red cabinet (id 0) and a
    blue tv (id 1)."""
    objects = [make_box_object(0, (1.0, 1.0)),
               dataclasses.replace(make_box_object(1, (5.0, 1.0), category="tv"), color="blue")]
    spec = make_scene(objects=objects)
    office = Room(1, "office", Rect(3.0, 0.0, 6.0, 4.0), GREY, GREY)
    living = Room(0, "living room", Rect(0.0, 0.0, 3.0, 4.0), GREY, GREY)
    return dataclasses.replace(spec, rooms=(living, office))


def _views(n_cabinet, n_tv, v=2):
    """V views of 10 x 10 px: view 0 has n_cabinet cabinet and n_tv tv pixels, the rest wall."""
    category = np.full((v, 10, 10), semantics.CATEGORY_ID["wall"], np.uint8)
    instance = np.zeros((v, 10, 10), np.int32)
    flat_c, flat_i = category[0].reshape(-1), instance[0].reshape(-1)
    flat_c[:n_cabinet], flat_i[:n_cabinet] = CABINET, 1
    flat_c[50:50 + n_tv], flat_i[50:50 + n_tv] = TV, 2
    return Views(np.zeros((v, 10, 10, 3), np.uint8), np.ones((v, 10, 10), np.float32), category, instance,
                 np.zeros(v))


def test_a_category_covering_exactly_min_fraction_of_one_view_counts():
    """min_fraction 0.05 of a 100 px view is 5 px: 5 cabinet px count, 4 tv px do not; the
    threshold is per view (100 px), not over all views (200 px)."""
    cats, cols, _ = view_labels(_views(5, 4), _scene(), (1.0, 2.0), min_fraction=0.05)
    cab, tv = semantics.OBJECT_CATEGORIES.index("cabinet"), semantics.OBJECT_CATEGORIES.index("tv")
    red, blue = list(semantics.COLORS).index("red"), list(semantics.COLORS).index("blue")
    assert cats.shape == (2, 18) and cols.shape == (2, 11)
    assert cats[0, cab] and not cats[0, tv] and cats[0].sum() == 1
    assert cols[0, red] and not cols[0, blue] and cols[0].sum() == 1
    assert not cats[1].any() and not cols[1].any()
    cats, cols, _ = view_labels(_views(5, 5), _scene(), (1.0, 2.0), min_fraction=0.05)
    assert cats[0, tv] and cols[0, blue]  # instance 2 is object 1, the blue tv


def test_the_room_label_is_the_room_the_camera_stands_in():
    views = _views(0, 0)
    assert view_labels(views, _scene(), (1.0, 2.0))[2] == semantics.ROOM_TYPES.index("living room")
    assert view_labels(views, _scene(), (4.5, 2.0))[2] == semantics.ROOM_TYPES.index("office")


def test_min_fraction_must_be_inside_zero_one():
    with pytest.raises(ConfigError, match="min_fraction"):
        ViewDataConfig(min_fraction=0.0)
    with pytest.raises(ConfigError, match="min_fraction"):
        ViewDataConfig(min_fraction=1.0)
