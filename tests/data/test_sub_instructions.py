import numpy as np
import pytest

from dgnav.data.sub_instructions import along_path_m, current_sub_instruction, distance_to_path_m


def test_along_path_projects_onto_the_nearest_segment():
    path = [(0, 0), (4, 0), (4, 3)]  # 4 m east, then 3 m north
    assert along_path_m(path, (0, 0)) == 0.0
    assert along_path_m(path, (2.0, 0.5)) == pytest.approx(2.0)  # beside the first leg
    assert along_path_m(path, (4.6, 1.0)) == pytest.approx(5.0)  # beside the second leg
    assert along_path_m(path, (9.0, 9.0)) == pytest.approx(7.0)  # past the end: the end
    assert along_path_m([(1, 1)], (3, 3)) == 0.0
    assert distance_to_path_m(path, (2.0, 0.5)) == pytest.approx(0.5)
    assert distance_to_path_m(path, (4.6, 1.0)) == pytest.approx(0.6)
    assert distance_to_path_m(path, (7.0, 7.0)) == pytest.approx(5.0)  # past the end: to the end (4, 3)
    assert distance_to_path_m([(1, 1)], (4, 5)) == pytest.approx(5.0)


def test_the_current_sub_instruction_is_the_first_event_still_ahead():
    at_m = [-1.0, 0.0, 2.0, 5.0, 9.0]  # a filler before the start, the initial turn, ..., the stop
    assert current_sub_instruction(at_m, 0.0) == 1
    assert current_sub_instruction(at_m, 1.9) == 2
    assert current_sub_instruction(at_m, 2.2) == 2  # just past the event: within the tolerance
    assert current_sub_instruction(at_m, 2.3) == 3
    assert current_sub_instruction(at_m, 8.0) == 4
    assert current_sub_instruction(at_m, 12.0) == 4  # every event behind: the stop
    with pytest.raises(ValueError):
        current_sub_instruction([], 1.0)
    assert isinstance(current_sub_instruction(np.array([0.5]), 0.0), int)
