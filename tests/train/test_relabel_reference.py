"""Relabelling with prefixes walked leg by leg, a house's distance fields kept, and the faster
navmesh and analyse_path (issue 50) against the original kept here (:func:`reference_relabel_chunk`,
on :class:`ReferenceNavMesh` and :func:`reference_analyse_path`): the same steps, written to the same
chunk bytes."""

from __future__ import annotations

from dataclasses import asdict

import numpy as np
import pytest

from dgnav.agent.graph_inputs import token_positions
from dgnav.agent.teacher import GeodesicTeacher
from dgnav.data.augment import STYLE
from dgnav.data.instructions import generate_instruction
from dgnav.data.store import Benchmark
from dgnav.data.sub_instructions import along_path_m
from dgnav.errors import SceneError
from dgnav.io import dumps_json, gzip_bytes
from dgnav.sim.navmesh import NavMesh
from dgnav.sim.scene_spec import Rect
from dgnav.train.offline import CollectConfig, collect_rollouts, load_rollouts
from dgnav.train.relabel import (
    FIELD_CACHE_BYTES,
    RelabelConfig,
    RelabelledStep,
    WalkedPrefixes,
    _relabel_chunk,
    recover_heading,
    teacher_label,
    walked_route,
)
from tests.conftest import make_scene
from tests.data.test_path_facts_reference import reference_analyse_path
from tests.sim.test_navmesh_reference import ReferenceNavMesh


def reference_walked_route(navmesh, positions: np.ndarray) -> np.ndarray:
    """The original walked route: the whole prefix again, leg by leg."""
    legs = [positions[:1]]
    for a, b in zip(positions[:-1], positions[1:]):
        if np.linalg.norm(b - a) < 1e-6:
            continue
        try:
            legs.append(navmesh.shortest_path(a, b)[1:])
        except SceneError:
            legs.append(b[None])
    return np.concatenate(legs)


def reference_relabel_chunk(args) -> tuple[list[dict], tuple[int, int]]:
    """The original ``_relabel_chunk``: every prefix walked again, the original navmesh (8 fields
    cached) and the original analyse_path."""
    bench_root, dataset, rollouts, first, cfg, episodes = args  # episodes: id -> Episode of these rollouts
    bench, navmeshes = Benchmark(bench_root), {}
    out, agree, checked = [], 0, 0
    for n, r in enumerate(rollouts):
        i = first + n
        e = episodes[r["episode_id"]]
        spec = bench.scene(e.scene_id)
        navmesh = navmeshes.setdefault(e.scene_id, ReferenceNavMesh.from_scene(spec))
        nodes = bench.navgraph(e.scene_id).nodes
        cells = [navmesh.grid.cell_of(p) for p in nodes]
        positions = np.array([rec.position_xy for rec in r["records"]], float)
        rng = np.random.default_rng([cfg.seed, i])
        for k, rec in enumerate(r["records"]):
            if rec.label < 0:
                continue
            here = positions[k]
            heading = rec.heading_rad if rec.heading_rad is not None else \
                recover_heading(rec, positions[:k + 1], e.start_heading_rad)
            ghosts = token_positions(rec, here, heading)[rec.num_visited:]
            agree += teacher_label(GeodesicTeacher(navmesh, e.goal_xy), rec, ghosts) == rec.label
            checked += 1
            origin = here
            start = origin if navmesh.is_navigable(origin) else navmesh.snap(origin)
            if start is None:
                continue
            field = navmesh.distance_field(start)
            d_nodes = np.array([field[c] for c in cells])
            near = np.flatnonzero((d_nodes >= cfg.min_goal_m) & (d_nodes <= cfg.max_goal_m))
            if not len(near):
                continue
            prefix = reference_walked_route(navmesh, positions[:k + 1])
            for goal in nodes[rng.choice(near, size=min(cfg.goals_per_step, len(near)), replace=False)]:
                try:
                    path = np.concatenate([prefix, navmesh.shortest_path(origin, goal)[1:]])
                except SceneError:
                    continue
                gen = generate_instruction(reference_analyse_path(spec, path, e.start_heading_rad), rng, STYLE[dataset])
                label = teacher_label(GeodesicTeacher(navmesh, goal), rec, ghosts)
                subs = tuple((int(s.start), int(s.end), float(s.at_m)) for s in gen.sub_instructions)
                out.append(asdict(RelabelledStep(i, k, (float(goal[0]), float(goal[1])), gen.text, label, subs,
                                                 float(along_path_m(path, origin)))))
    return out, (agree, checked)


@pytest.fixture(scope="module")
def recorded(smoke_benchmark, models, tmp_path_factory):
    """(benchmark folder, train rollouts as relabelling gets them, their episodes by id)."""
    root = smoke_benchmark[0]
    cfg = CollectConfig(split="train", max_paths=3, shard_size=3, rollouts_per_path=2, max_planning_steps=6,
                        deviation_p=0.5)
    rollouts = load_rollouts(collect_rollouts(root, tmp_path_factory.mktemp("rollouts"), *models, cfg,
                                              progress=False))
    episodes = {str(e.episode_id): e for e in Benchmark(root).episodes("R2R_CE", "train")}
    return root, [{"episode_id": r["episode_id"], "records": r["records"]} for r in rollouts], episodes


@pytest.mark.slow
@pytest.mark.parametrize("config", [RelabelConfig(goals_per_step=2), RelabelConfig(seed=3)], ids=["goals", "seed3"])
def test_relabelled_chunks_are_the_originals_byte_for_byte(recorded, config):
    root, rollouts, episodes = recorded
    args = (str(root), "R2R_CE", rollouts, 5, config, {r["episode_id"]: episodes[r["episode_id"]] for r in rollouts})
    got, want = _relabel_chunk(args), reference_relabel_chunk(args)
    assert got == want
    chunk = lambda result: gzip_bytes(dumps_json({"steps": result[0], "own_goal_agreement": result[1]}).encode())
    assert chunk(got) == chunk(want)  # what relabel_goals writes
    steps = [RelabelledStep(**s) for s in got[0]]
    assert len({(s.rollout, s.step) for s in steps}) > 10  # states of every rollout


def test_walked_prefixes_are_the_walked_routes(recorded):
    root, rollouts, episodes = recorded
    bench = Benchmark(root)
    for r in rollouts[:3]:
        positions = np.array([rec.position_xy for rec in r["records"]], float)
        positions = np.concatenate([positions[:2], positions[1:2], positions[2:]])  # a move of length 0
        nav = bench.navmesh(episodes[r["episode_id"]].scene_id)
        walked = WalkedPrefixes(nav, positions)
        for b in [0, len(positions) - 1, *range(len(positions))]:  # longest first, then growing
            want = walked_route(nav, positions[:b + 1])
            assert np.array_equal(walked.upto(b), want) and np.array_equal(want, reference_walked_route(
                nav, positions[:b + 1]))


def test_walked_prefixes_step_over_a_wall_as_the_walked_route_does():
    split = NavMesh.from_scene(make_scene(walls=[Rect(2.95, 0.0, 3.05, 4.0)]))  # two halves, no way between
    positions = np.array([(1.0, 1.0), (1.0, 3.0), (5.0, 3.0), (5.0, 1.0), (5.0, 1.0)])
    walked = WalkedPrefixes(split, positions)
    assert np.array_equal(walked.upto(4), reference_walked_route(split, positions))
    assert np.array_equal(walked.upto(2)[-1], positions[2])  # across the wall: the next position alone
    assert split.field_cache_size == 8 and FIELD_CACHE_BYTES // split.field_nbytes > 8
