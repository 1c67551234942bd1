"""Hand-made cases of analyse_path's facts (the generated houses' cases are in
test_path_facts_reference.py and test_instructions.py)."""

import pytest

from dgnav.data.path_facts import AROUND_MIN_DEG, Turn


@pytest.mark.parametrize("angle_deg, direction", [(AROUND_MIN_DEG, "around"), (-AROUND_MIN_DEG, "around"),
                                                  (149.0, "left"), (-149.0, "right"), (35.0, "left")])
def test_a_turn_of_at_least_150_degrees_is_around(angle_deg, direction):
    """A bend of AROUND_MIN_DEG or more either way is "around" (as an initial turn of 150 deg is in the
    instruction generator), below it the sign says left (counter-clockwise) or right."""
    assert Turn(1.0, 1, angle_deg).direction == direction
