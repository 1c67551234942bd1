import math

import numpy as np
import pytest

from dgnav.data import coords


def test_position_round_trip_and_axes():
    assert coords.to_habitat_position((1.5, 2.0), 0.0) == [1.5, 0.0, -2.0]
    assert coords.from_habitat_position([1.5, 0.3, -2.0]) == (1.5, 2.0)
    pts = np.array([[0.0, 1.0], [2.0, -3.0]])
    assert np.allclose(coords.from_habitat_path(coords.to_habitat_path(pts)), pts)


@pytest.mark.parametrize("heading", np.linspace(-3.1, 3.1, 13))
def test_heading_round_trip(heading):
    q = coords.heading_to_quaternion(heading)
    assert math.isclose(np.linalg.norm(q), 1.0)
    assert coords.quaternion_to_heading(q) == pytest.approx(heading)


def test_habitat_identity_faces_minus_z():
    # Habitat's identity rotation faces -z, which is +y on our floor: heading pi/2.
    assert coords.quaternion_to_heading([0, 0, 0, 1]) == pytest.approx(math.pi / 2)
    # A +90 deg yaw about +y faces -x: heading pi.
    s = math.sin(math.pi / 4)
    assert abs(coords.quaternion_to_heading([0, s, 0, s])) == pytest.approx(math.pi)
