import pytest

from dgnav.errors import ConfigError, DatasetError
from dgnav.eval.evaluate import EvalConfig
from dgnav.eval.frontier import backtrack_ranks, memory_agreement
from dgnav.mapping.adaptive import GammaConfig
from dgnav.stages import eval_tag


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


def test_memory_agreement_replays_the_pooled_choice_on_the_planners_own_decisions():
    rows = {r["weight"]: r for r in memory_agreement([A, B], weights=(0.0, 0.5, 1.0))}
    for r in rows.values():
        assert (r["on_steps"], r["off_steps"], r["back_steps"]) == (3, 2, 1)
        assert r["on_route"] == pytest.approx(200 / 3)
    # w = 0: the planner's own choices
    assert (rows[0.0]["off_route"], rows[0.0]["off_route_back"]) == (50.0, 0.0)
    # w = 0.5: ghost 2 pools to sqrt(0.28 * 0.35) = 0.313 < 0.32, so still ghost 3
    assert (rows[0.5]["off_route"], rows[0.5]["off_route_back"]) == (50.0, 0.0)
    # w = 1: ghost 2's first 0.35 beats 0.32 and 0.30: back, as the teacher
    assert (rows[1.0]["off_route"], rows[1.0]["off_route_back"]) == (100.0, 100.0)


def test_records_without_the_planners_probabilities_are_refused_by_name():
    old = {"episode_id": "old", "shadow": [{k: v for k, v in A["shadow"][0].items() if k != "policy_p"}]}
    with pytest.raises(DatasetError, match="old.*policy_p"):
        memory_agreement([old])
    with pytest.raises(DatasetError, match="old.*policy_p"):
        backtrack_ranks([old])


def test_frontier_memory_is_a_planner_share_claimed_and_tagged_only_when_on():
    assert "frontier_memory" not in EvalConfig().to_dict()
    assert EvalConfig(frontier_memory=0.5).to_dict()["frontier_memory"] == 0.5
    for bad in ({"frontier_memory": 1.5}, {"frontier_memory": 0.5, "policy": "random"}):
        with pytest.raises(ConfigError, match="frontier_memory"):
            EvalConfig(**bad)
    assert eval_tag("R2R_CE", "val_unseen", GammaConfig(), teacher_shadow=True, frontier_memory=0.5) == \
        "R2R_CE_val_unseen_fixed0.5_learned_shadow_memory0.5"
