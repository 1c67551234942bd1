from collections import Counter

import numpy as np
import pytest

from dgnav.data.instructions import generate_instruction
from dgnav.data.path_facts import analyse_path
from dgnav.data.store import Benchmark
from dgnav.errors import ConfigError, DatasetError
from dgnav.eval.speaker_oracle import (
    WORD_CLASSES,
    SpeakerOracleConfig,
    candidate_routes,
    choose,
    f1,
    grams,
    speaker_oracle,
)
from tests.conftest import built_house


def test_grams_count_words_and_bigrams_and_drop_a_class():
    assert grams("Turn left, turn LEFT.") == Counter({"turn": 2, "left": 2, ("turn", "left"): 2, ("left", "turn"): 1})
    g = grams("pass the red sofa", WORD_CLASSES["landmarks"])
    assert g == Counter({"pass": 1, "the": 1, ("pass", "the"): 1})


def test_f1_known_answers():
    a, b = Counter({"x": 2, "y": 1}), Counter({"x": 1, "z": 1})
    assert f1(a, a) == 1.0
    assert f1(a, b) == pytest.approx(2 * 1 / 5)
    assert f1(a, Counter({"q": 1})) == 0.0 and f1(Counter(), Counter()) == 0.0


def test_choose_takes_the_closest_text_of_any_route():
    routes = [(np.zeros(2), [grams("go left"), grams("stop by the sofa")]),
              (np.ones(2), [grams("then stop by the bed")])]
    best, scores = choose(routes, "stop by the bed")
    assert best == 1 and scores[1] > scores[0] > 0
    assert choose(routes, "stop by the sofa")[0] == 0


def test_a_routes_own_speaker_text_scores_one():
    spec, _, graph = built_house(3)
    start = next(k for k, kind in enumerate(graph.kinds) if kind in ("free", "junction"))
    routes = candidate_routes(spec, graph, graph.nodes[start], 0.4, (5.0, 20.0), samples=2)
    assert routes, "the house has goals 5-20 m from its first free node"
    goal_xy = routes[len(routes) // 2][0]
    g = graph.nearest_node(goal_xy)
    facts = analyse_path(spec, graph.nodes[graph.shortest_node_path(start, g)], 0.4)
    text = generate_instruction(facts, np.random.default_rng([start, g])).text  # the oracle's first sample
    best, scores = choose(routes, text)
    assert scores[len(routes) // 2] == 1.0 and scores[best] == 1.0


def test_a_start_off_the_graph_is_refused():
    spec, _, graph = built_house(3)
    with pytest.raises(DatasetError, match="no nav graph node"):
        candidate_routes(spec, graph, graph.nodes[0] + 0.3, 0.0, (5.0, 20.0), samples=1)


def test_config_validation():
    with pytest.raises(ConfigError, match="samples"):
        SpeakerOracleConfig(samples=0)
    with pytest.raises(ConfigError, match="unknown word classes"):
        SpeakerOracleConfig(without=("verbs",))
    assert SpeakerOracleConfig(without=("rooms", "directions")).dropped == WORD_CLASSES["rooms"] | WORD_CLASSES[
        "directions"]


def test_speaker_oracle_on_the_smoke_benchmark(smoke_benchmark):
    root, _ = smoke_benchmark
    episodes = Benchmark(root).episodes("R2R_CE", "val_unseen")
    config = SpeakerOracleConfig(samples=3)
    rows = speaker_oracle(root, "val_unseen", config, progress=False)
    assert [r["episode_id"] for r in rows] == [e.episode_id for e in episodes]
    for r in rows:
        assert r["n"] >= 1 and 0 < r["chance"] <= 1 and 1 <= r["rank"] <= r["n"]
    assert speaker_oracle(root, "val_unseen", config, progress=False) == rows
    # the words place the goal far better than a shuffled instruction or a random candidate
    assert np.mean([r["true"] for r in rows]) > max(np.mean([r["shuffled"] for r in rows]),
                                                     np.mean([r["chance"] for r in rows]))
