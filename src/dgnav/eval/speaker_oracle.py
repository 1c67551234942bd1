"""The speaker oracle: how well the words pick the goal, for an agent that knows the house.

A yardstick with no learning, for what a benchmark's instructions allow (ours). For an R2R
episode the oracle knows the house's navigation graph and the benchmark's own instruction
generator (:func:`dgnav.data.instructions.generate_instruction`, the speaker). Every graph node the
benchmark's path sampler could have drawn as the goal (a free or junction node whose graph
distance from the start lies in ``[lo, 1.3 hi]`` of the split's geodesic range, as
:mod:`dgnav.data.benchmark` samples) is a candidate; its route is the graph's shortest path from
the start node, described from the start heading (:func:`dgnav.data.path_facts.analyse_path`). The
oracle writes ``samples`` instructions per candidate and scores the episode's instruction x by the
closest of them:

    score(c) = max_k F1(grams(x), grams(speaker_k(c)))        grams: word unigrams + bigrams

and goes to the best candidate (the first on ties); a success is a candidate within the goal
radius of the true goal (geodesic, :meth:`~dgnav.sim.navmesh.NavMesh.distance_to_goal`).

It is a lower bound on what the words and a full map allow (the text match is crude). It bounds
no exploring agent either way: such an agent knows less of the house, but may read the words
better. ``without`` drops a class of words (:data:`WORD_CLASSES`) from both sides of the match:
what the choice rests on. Environment side: no torch.
"""

from __future__ import annotations

import re
from collections import Counter
from dataclasses import dataclass

import numpy as np
from scipy.sparse.csgraph import dijkstra
from tqdm.auto import tqdm

from dgnav.data.instructions import generate_instruction
from dgnav.data.path_facts import analyse_path
from dgnav.data.store import Benchmark
from dgnav.errors import ConfigError, DatasetError
from dgnav.eval.shuffle import shuffled_across_paths
from dgnav.sim.semantics import COLORS, OBJECT_CATEGORIES, ROOM_TYPES

WORD_CLASSES = {
    "landmarks": frozenset(COLORS) | frozenset(OBJECT_CATEGORIES),
    "rooms": frozenset(w for r in ROOM_TYPES for w in r.split()) | {"room", "corridor"},
    "directions": frozenset({"left", "right", "around", "back", "straight", "ahead", "first", "second", "third"}),
}
START_NODE_TOL_M = 0.05  # the benchmark's starts are graph nodes


@dataclass(frozen=True)
class SpeakerOracleConfig:
    samples: int = 20  # instructions written per candidate route
    without: tuple[str, ...] = ()  # word classes dropped from the match (WORD_CLASSES)
    shuffle_seed: int = 0  # the evaluation's shuffle across paths, as EvalConfig.seed

    def __post_init__(self):
        if self.samples < 1:
            raise ConfigError(f"SpeakerOracleConfig.samples must be >= 1, got {self.samples}")
        unknown = sorted(set(self.without) - set(WORD_CLASSES))
        if unknown:
            raise ConfigError(f"SpeakerOracleConfig.without: unknown word classes {unknown}; "
                              f"choose from {sorted(WORD_CLASSES)}")

    @property
    def dropped(self) -> frozenset:
        return frozenset().union(*(WORD_CLASSES[c] for c in self.without))


def grams(text: str, drop: frozenset = frozenset()) -> Counter:
    """Word unigrams and bigrams of ``text`` (lower case, letters only), the words in ``drop`` left out."""
    words = [w for w in re.findall(r"[a-z]+", text.lower()) if w not in drop]
    return Counter(words) + Counter(zip(words, words[1:]))


def f1(a: Counter, b: Counter) -> float:
    """F1 of two multisets: 2 |a & b| / (|a| + |b|)."""
    common = sum((a & b).values())
    return 2 * common / (sum(a.values()) + sum(b.values())) if common else 0.0


def candidate_routes(spec, graph, start_xy, heading_rad: float, range_m: tuple[float, float], samples: int,
                     drop: frozenset = frozenset()) -> list[tuple[np.ndarray, list[Counter]]]:
    """[(goal node xy (2,), the grams of ``samples`` speaker instructions of its route)] from a start."""
    start = graph.nearest_node(start_xy)
    if np.linalg.norm(graph.nodes[start] - np.asarray(start_xy, float)) > START_NODE_TOL_M:
        raise DatasetError(f"scene {graph.scene_id}: start {tuple(start_xy)} is no nav graph node")
    dist, pred = dijkstra(graph.adjacency(), indices=start, return_predecessors=True)
    lo, hi = range_m
    out = []
    for g, kind in enumerate(graph.kinds):
        if kind not in ("free", "junction") or not lo <= dist[g] <= 1.3 * hi:
            continue
        path = [g]
        while path[-1] != start:
            path.append(int(pred[path[-1]]))
        facts = analyse_path(spec, graph.nodes[path[::-1]], heading_rad)
        rng = np.random.default_rng([start, g])  # the same texts for every episode from this start
        out.append((graph.nodes[g], [grams(generate_instruction(facts, rng).text, drop) for _ in range(samples)]))
    return out


def choose(routes, text: str, drop: frozenset = frozenset()) -> tuple[int, np.ndarray]:
    """(the index of the best route for ``text``, every route's score (C,))."""
    target = grams(text, drop)
    scores = np.array([max(f1(target, s) for s in texts) for _, texts in routes])
    return int(np.argmax(scores)), scores


def speaker_oracle(bench_root, split: str = "val_unseen", config: SpeakerOracleConfig | None = None,
                   progress: bool = True) -> list[dict]:
    """One row per R2R episode of ``split``: its id, candidates ``n``, ``chance`` (the share of
    candidates that succeed), ``true`` / ``shuffled`` (success with its own words / with the words
    shuffled across paths) and ``rank`` (the true goal node's rank, 1 = best, by its own words)."""
    config = config or SpeakerOracleConfig()
    bench = Benchmark(bench_root)
    cfg = bench.manifest["config"]
    episodes = bench.episodes("R2R_CE", split)
    if not episodes:
        raise DatasetError(f"{bench.split_path('R2R_CE', split)}: no episodes")
    perm = shuffled_across_paths([e.trajectory_id for e in episodes], np.random.default_rng([config.shuffle_seed, 99]))
    drop, cache, rows = config.dropped, {}, []
    for k, ep in enumerate(tqdm(episodes, desc=f"speaker oracle [{split}]", disable=not progress)):
        key = (ep.scene_id, ep.start_xy, ep.start_heading_rad)
        if key not in cache:
            cache[key] = candidate_routes(bench.scene(ep.scene_id), bench.navgraph(ep.scene_id), ep.start_xy,
                                          ep.start_heading_rad, tuple(cfg["r2r_geodesic_m"]), config.samples, drop)
        routes, nav = cache[key], bench.navmesh(ep.scene_id)
        if not routes:
            raise DatasetError(f"episode {ep.episode_id}: no candidate goal in the sampler's range")
        near = np.array([nav.distance_to_goal(xy, ep.goal_xy) <= cfg["goal_radius_m"] for xy, _ in routes])
        best, scores = choose(routes, ep.instruction.instruction_text, drop)
        shuffled, _ = choose(routes, episodes[perm[k]].instruction.instruction_text, drop)
        own = int(np.argmin([np.linalg.norm(xy - np.asarray(ep.goal_xy)) for xy, _ in routes]))
        rows.append({"episode_id": ep.episode_id, "n": len(routes), "chance": float(near.mean()),
                     "true": bool(near[best]), "shuffled": bool(near[shuffled]),
                     "rank": int((scores > scores[own]).sum()) + 1})
    return rows
