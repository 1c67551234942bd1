import math

import numpy as np
import pytest

from dgnav.agent.frontier_memory import FrontierMemory
from dgnav.agent.policies import PlannerPolicy
from dgnav.errors import ConfigError, DgnavError
from dgnav.model.batch import StepRecord
from tests.agent.test_lockstep import tiny_planner_and_encoder


def test_weight_zero_is_the_planner_alone_and_weight_one_its_first_judgement():
    alone, first = FrontierMemory(0.0), FrontierMemory(1.0)
    # decision 1: ghosts 3 and 4; the planner prefers 3
    assert alone.choose([3, 4], 0.1, [0.6, 0.3]) == first.choose([3, 4], 0.1, [0.6, 0.3]) == 3
    # decision 2: ghost 3 was taken; 4 stays, 7 is new and now preferred
    assert alone.choose([4, 7], 0.1, [0.2, 0.7]) == 7
    assert first.choose([4, 7], 0.1, [0.2, 0.7]) == 7  # 7's first judgement is this one: 0.7 > 0.3
    # decision 3: 4 still 0.3 at first sight, now 0.05; 8 is new at 0.25
    assert alone.choose([4, 8], 0.05, [0.05, 0.25]) == 8
    assert first.choose([4, 8], 0.05, [0.05, 0.25]) == 4  # goes back to the earlier frontier
    assert first.first_logp == pytest.approx({3: math.log(0.6), 4: math.log(0.3), 7: math.log(0.7),
                                              8: math.log(0.25)})


def test_the_pooled_score_is_a_weighted_geometric_mean_and_stop_keeps_its_present_score():
    memory = FrontierMemory(0.5)
    memory.pooled([1], 0.2, [0.8])
    score = memory.pooled([1, 2], 0.3, [0.2, 0.5])
    assert score == pytest.approx([math.log(0.3), 0.5 * math.log(0.2) + 0.5 * math.log(0.8), math.log(0.5)])
    assert memory.choose([1, 2], 0.9, [0.05, 0.05]) == -1  # STOP
    assert FrontierMemory(0.5).choose([5], 0.0, [0.0]) == -1  # masked everywhere: the tie goes to STOP


@pytest.mark.parametrize("weight", [-0.1, 1.5])
def test_the_weight_must_be_a_share(weight):
    with pytest.raises(ConfigError, match="weight"):
        FrontierMemory(weight)


def test_the_planner_policy_pools_over_its_ghost_tokens_and_reports_their_probabilities():
    planner, encoder = tiny_planner_and_encoder(0, graph_layers=1, text_layers=0, pano_layers=0)
    words = np.ones((3, 384), np.float32)
    plain, memory = (PlannerPolicy(planner, encoder, words, frontier_memory=w) for w in (0.0, 1.0))
    # tokens: STOP, 2 visited nodes (masked), then the ghosts
    first, then, last = (StepRecord(num_visited=v, ghost_ids=ids, ghost_sources=[], pos_features=None, dist_m=None)
                         for v, ids in ((2, [5, 6]), (3, [6, 9]), (4, [6, 11])))
    for policy in (plain, memory):
        assert policy._choose(first, np.array([0.1, 0.0, 0.0, 0.3, 0.6]))[0] == 6
    assert plain._choose(then, np.array([0.1, 0.0, 0.0, 0.0, 0.2, 0.7]))[0] == 9
    ghost, stop_p = memory._choose(then, np.array([0.1, 0.0, 0.0, 0.0, 0.2, 0.7]))
    assert (ghost, stop_p) == (9, pytest.approx(0.1))  # 9's only judgement (0.7) beats 6's first (0.6)
    last_p = np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.2, 0.5])
    assert plain._choose(last, last_p)[0] == 11
    assert memory._choose(last, last_p)[0] == 6  # back to 6, first judged at 0.6 > 0.5
    assert memory.token_probs() == {"-1": 0.1, "6": 0.2, "11": 0.5}
    with pytest.raises(DgnavError, match="greedily"):
        PlannerPolicy(planner, encoder, words, sample=True, frontier_memory=0.5)
