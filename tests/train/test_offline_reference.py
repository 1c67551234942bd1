"""Teacher recording with the teacher on the environment's navmesh, the faster navmesh and the
panorama memo (issue 50) against the original set-up, the teacher on a navmesh of its own, both
navmeshes the original (:class:`~tests.sim.test_navmesh_reference.ReferenceNavMesh`) and every
panorama rendered and encoded anew: the same shard, byte for byte."""

from __future__ import annotations

import pytest

import dgnav.sim.env as env_module
import dgnav.train.offline as offline
from dgnav.data.episode import episodes_by_path
from dgnav.data.store import Benchmark
from dgnav.train.offline import CollectConfig, _collect_shard
from tests.sim.test_navmesh_reference import ReferenceNavMesh


@pytest.mark.slow
@pytest.mark.parametrize("dataset, teacher", [("R2R_CE", "spl"), ("RxR_CE", "ndtw")])
def test_a_recorded_shard_is_the_originals_byte_for_byte(smoke_benchmark, models, monkeypatch, dataset, teacher):
    root = smoke_benchmark[0]
    bench = Benchmark(root)
    cfg = CollectConfig(dataset=dataset, teacher=teacher, rollouts_per_path=2, max_planning_steps=5,
                        deviation_p=0.5)
    ids = list(episodes_by_path(cfg.episodes(bench)))[:3]
    args = (str(root), ids, 0, cfg, *map(str, models))
    got = _collect_shard(args)
    make_teacher = offline.make_teacher
    monkeypatch.setattr(offline, "PANORAMA_MEMO", 0)
    monkeypatch.setattr(env_module, "NavMesh", ReferenceNavMesh)  # the environment's navmesh
    monkeypatch.setattr(offline, "make_teacher", lambda policy, navmesh, episode, reference=None: make_teacher(
        policy, ReferenceNavMesh.from_scene(bench.scene(episode.scene_id)), episode, reference))
    assert _collect_shard(args) == got
