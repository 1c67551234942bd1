from collections import Counter
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.sparse.csgraph import dijkstra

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


def test_a_routes_own_words_rank_it_far_above_chance():
    """A fresh instruction of each candidate's route (not one of the oracle's samples) ranks its own
    route near the top of the 27 candidates: median 2 here. Routes described from the goal back give
    median 6; texts paired with the wrong goals, 14 (chance)."""
    spec, _, graph = built_house(3)
    start = next(k for k, kind in enumerate(graph.kinds) if kind in ("free", "junction"))
    routes = candidate_routes(spec, graph, graph.nodes[start], 0.4, (5.0, 20.0), samples=2)
    assert len(routes) >= 20, "the house has goals 5-20 m from its first free node"
    ranks = []
    for i, (goal_xy, _) in enumerate(routes):
        g = graph.nearest_node(goal_xy)
        facts = analyse_path(spec, graph.nodes[graph.shortest_node_path(start, g)], 0.4)
        text = generate_instruction(facts, np.random.default_rng([99, g])).text  # another draw than the oracle's
        _, scores = choose(routes, text)
        ranks.append(int((scores > scores[i]).sum()) + 1)
    assert np.median(ranks) <= len(routes) / 8
    assert np.mean(np.array(ranks) == 1) >= 0.2  # chance: 1 / 27


def no_speaker(monkeypatch):
    """candidate_routes without writing instructions: only its goal set is tested (much faster)."""
    import dgnav.eval.speaker_oracle as so

    monkeypatch.setattr(so, "analyse_path", lambda spec, path, heading: None)
    monkeypatch.setattr(so, "generate_instruction", lambda facts, rng: SimpleNamespace(text=""))


def test_every_smoke_episodes_goal_is_a_candidate_of_its_start(smoke_benchmark, monkeypatch):
    """The sampler's own draws, in every split: goals up to 1.3 x the range's top by graph distance,
    junction nodes too. Were the true goal no candidate, "rank" would rank the nearest other one."""
    no_speaker(monkeypatch)
    bench = Benchmark(smoke_benchmark[0])
    range_m = tuple(bench.manifest["config"]["r2r_geodesic_m"])
    checked = 0
    for split in ("train", "val_seen", "val_unseen", "test"):
        for ep in bench.episodes("R2R_CE", split):
            routes = candidate_routes(bench.scene(ep.scene_id), bench.navgraph(ep.scene_id), ep.start_xy,
                                      ep.start_heading_rad, range_m, samples=1)
            assert min(np.linalg.norm(xy - np.asarray(ep.goal_xy)) for xy, _ in routes) < 1e-3, ep.episode_id
            checked += 1
    assert checked >= 30


def test_the_candidates_hold_the_path_samplers_support_on_a_smoke_house(smoke_benchmark, monkeypatch):
    """Every goal the path sampler of dgnav.data.benchmark could draw from a start: a free or
    junction node with graph distance in [lo, 1.3 hi] and geodesic distance in [lo, hi]."""
    no_speaker(monkeypatch)
    bench = Benchmark(smoke_benchmark[0])
    lo, hi = bench.manifest["config"]["r2r_geodesic_m"]
    ep = bench.episodes("R2R_CE", "val_unseen")[0]
    graph, nav = bench.navgraph(ep.scene_id), bench.navmesh(ep.scene_id)
    start = graph.nearest_node(ep.start_xy)
    graph_m = dijkstra(graph.adjacency(), indices=start)
    support = [g for g, kind in enumerate(graph.kinds) if kind in ("free", "junction")
               and lo <= graph_m[g] <= 1.3 * hi and lo <= nav.distance_to_goal(graph.nodes[g], ep.start_xy) <= hi]
    assert sum(graph_m[g] > hi for g in support) >= 2  # goals past hi by graph distance, not by geodesic
    routes = candidate_routes(bench.scene(ep.scene_id), graph, ep.start_xy, ep.start_heading_rad, (lo, hi), 1)
    candidates = {graph.nearest_node(xy) for xy, _ in routes}
    assert set(support) <= candidates and len(support) >= 50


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


def test_rows_on_hand_made_candidates_and_one_route_set_per_start_and_heading(smoke_benchmark, monkeypatch):
    """With stand-in candidates per start -- the start itself (no words; a goal lies lo or more away, past
    the goal radius) and each goal drawn from that start (its episodes' own instructions) -- every
    episode's own words pick its goal: true, rank 1 (rank counts only strictly better candidates),
    chance = 1 / n. The smoke split's 4 paths share one start node, each with its own start heading: the
    routes are described from the heading, so each heading gets its own candidate set (not the cached
    set of another path)."""
    import dgnav.eval.speaker_oracle as so

    root = smoke_benchmark[0]
    episodes = Benchmark(root).episodes("R2R_CE", "val_unseen")
    goals: dict = {}  # (scene, start) -> goal -> its episodes' instructions
    for ep in episodes:
        goals.setdefault((ep.scene_id, ep.start_xy), {}).setdefault(ep.goal_xy, []).append(
            ep.instruction.instruction_text)
    starts = {(ep.start_xy, round(ep.start_heading_rad, 6)) for ep in episodes}
    assert len(starts) == 4 and len(goals) == 1, "the smoke paths start at one node, headed four ways"
    calls = []

    def routes(spec, graph, start_xy, heading_rad, range_m, samples, drop=frozenset()):
        calls.append((start_xy, round(heading_rad, 6)))
        own = goals[graph.scene_id, start_xy]
        return [(np.asarray(start_xy), [Counter()])] + [
            (np.asarray(goal), [grams(t, drop) for t in texts]) for goal, texts in own.items()]

    monkeypatch.setattr(so, "candidate_routes", routes)
    rows = speaker_oracle(root, "val_unseen", SpeakerOracleConfig(samples=1), progress=False)
    assert sorted(calls) == sorted(starts)  # one candidate set per start and heading, each built once
    for row, ep in zip(rows, episodes):
        n = 1 + len(goals[ep.scene_id, ep.start_xy])
        assert (row["episode_id"], row["n"], row["true"], row["rank"]) == (ep.episode_id, n, True, 1)
        assert row["chance"] == pytest.approx(1 / n)


def test_the_speaker_oracle_shuffles_as_the_evaluation_with_the_same_seed(smoke_benchmark, tmp_path, monkeypatch):
    """SpeakerOracleConfig.shuffle_seed is EvalConfig.seed: both draw the permutation across paths from
    the same generator state over the same trajectory ids, so the oracle's shuffled row reads the words
    the shuffled evaluation gave each episode. (Each call is stopped at the shuffle: no episode runs.)"""
    import dgnav.eval.evaluate as ev
    import dgnav.eval.speaker_oracle as so
    from dgnav.agent.teacher_eval import oracle_factory
    from dgnav.eval.evaluate import EvalConfig, Models, evaluate

    class Stop(Exception):
        pass

    seen = []

    def spy(ids, rng):
        seen.append((list(ids), rng.bit_generator.state))
        raise Stop

    monkeypatch.setattr(ev, "shuffled_across_paths", spy)
    monkeypatch.setattr(so, "shuffled_across_paths", spy)
    root = smoke_benchmark[0]
    with pytest.raises(Stop):
        evaluate(root, tmp_path, EvalConfig(policy="random", seed=3, shuffle_instructions=True),
                 Models(oracle_factory(Benchmark(root))), progress=False)
    with pytest.raises(Stop):
        speaker_oracle(root, "val_unseen", SpeakerOracleConfig(shuffle_seed=3), progress=False)
    (eval_ids, eval_state), (oracle_ids, oracle_state) = seen
    assert eval_ids == oracle_ids and eval_state == oracle_state
