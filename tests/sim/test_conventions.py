import math

import numpy as np

from dgnav.sim import conventions


def test_wrap_angle_range():
    angles = np.linspace(-10, 10, 1001)
    wrapped = conventions.wrap_angle(angles)
    assert np.all(wrapped > -math.pi) and np.all(wrapped <= math.pi)
    assert np.allclose(np.cos(wrapped), np.cos(angles)) and np.allclose(np.sin(wrapped), np.sin(angles))
    assert conventions.wrap_angle(-math.pi) == math.pi


def test_view_headings_counter_clockwise_from_heading():
    h = conventions.view_headings(0.5)
    assert h.shape == (12,)
    assert math.isclose(h[0], 0.5)
    assert math.isclose(h[3], 0.5 + math.pi / 2)  # view 3 looks left
    assert math.isclose(conventions.wrap_angle(h[9] - 0.5), -math.pi / 2)  # view 9 looks right
