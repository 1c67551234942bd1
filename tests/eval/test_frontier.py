import pytest

from dgnav.errors import DatasetError
from dgnav.eval.frontier import backtrack_ranks


def note(ghost_m, policy_p, teacher, choice):
    return {"here_m": 5.0, "ghost_m": {str(g): d for g, d in ghost_m.items()},
            "policy_p": {str(g): p for g, p in policy_p.items()}, "teacher": teacher, "choice": choice}


# A: off route after a wrong first move; at step 2 the teacher goes back to ghost 2, which the
# planner ranked 2nd of 2 when it appeared and ranks 3rd of 3 now; step 3 both stop.
A = {"episode_id": "a", "shadow": [
    note({1: 3.0, 2: 2.0}, {-1: 0.1, 1: 0.55, 2: 0.35}, teacher=2, choice=1),
    note({2: 2.0, 3: 4.0, 4: 4.5}, {-1: 0.1, 2: 0.28, 3: 0.32, 4: 0.30}, teacher=2, choice=3),
    note({2: 2.0, 4: 4.5, 5: 5.0}, {-1: 0.5, 2: 0.1, 4: 0.1, 5: 0.3}, teacher=-1, choice=-1)]}
# B: on route throughout
B = {"episode_id": "b", "shadow": [
    note({1: 1.0, 2: 3.0}, {-1: 0.2, 1: 0.7, 2: 0.1}, teacher=1, choice=1),
    note({2: 3.0, 3: 2.0}, {-1: 0.8, 2: 0.1, 3: 0.1}, teacher=-1, choice=-1)]}


def test_backtrack_ranks_reads_the_way_back_now_and_when_it_appeared():
    r = backtrack_ranks([A, B])
    assert r == {"steps": 1, "top_now": 0.0, "second_then": 100.0, "median_rank_now": 3.0, "median_rank_then": 2.0,
                 "median_ghosts_now": 3.0, "median_ghosts_then": 2.0}


def test_records_without_the_planners_probabilities_are_refused_by_name():
    old = {"episode_id": "old", "shadow": [{k: v for k, v in A["shadow"][0].items() if k != "policy_p"}]}
    with pytest.raises(DatasetError, match="old.*policy_p"):
        backtrack_ranks([old])


def test_a_ghosts_rank_counts_ties_against_it_and_leaves_stop_out():
    """_rank: 1 + the number of other ghosts at least as probable; STOP ("-1") is no ghost."""
    from dgnav.eval.frontier import _rank

    probs = {"-1": 0.9, "1": 0.3, "2": 0.3, "3": 0.1}
    assert _rank(probs, 2) == 2 and _rank(probs, 1) == 2  # the tie counts against each
    assert _rank(probs, 3) == 3
    assert _rank({"-1": 0.9, "4": 0.1}, 4) == 1  # only ghost: first, however likely STOP is
