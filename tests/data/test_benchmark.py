import gzip
import json

import numpy as np
import pytest

from dgnav.data import benchmark as bm
from dgnav.data.benchmark import BenchmarkConfig, build_benchmark
from dgnav.data.episode import load_dataset, load_gt
from dgnav.errors import ConfigError
from dgnav.io import sha256_file
from dgnav.sim.navmesh import NavMesh
from dgnav.sim.scene_spec import SceneSpec

SMOKE = BenchmarkConfig.for_profile("smoke")


@pytest.fixture
def built(smoke_benchmark):
    return smoke_benchmark


def load_scenes(out):
    scenes = {}
    for p in (out / "scenes").glob("house_*[0-9].json.gz"):
        spec = SceneSpec.from_json(gzip.decompress(p.read_bytes()).decode())
        scenes[spec.scene_id] = NavMesh.from_scene(spec)
    return scenes


def test_same_seed_gives_byte_identical_files(built, tmp_path):
    out, manifest = built
    again = build_benchmark(SMOKE, tmp_path / "again", workers=1, progress=False)
    assert again["files"] == manifest["files"]
    for rel, digest in manifest["files"].items():
        assert sha256_file(out / rel) == digest
    other = build_benchmark(BenchmarkConfig.for_profile("smoke", seed=1), tmp_path / "other", progress=False)
    assert other["files"] != manifest["files"]


def test_splits_load_validate_and_are_disjoint(built):
    out, manifest = built
    scenes = load_scenes(out)
    scene_sets = {}
    for dataset in ("R2R_CE", "RxR_CE"):
        for split in bm.SPLITS:
            episodes, vocab = load_dataset(out / dataset / split / f"{split}.json.gz", scenes)
            assert episodes, (dataset, split)
            assert vocab["num_vocab"] == len(vocab["word_list"]) > 10
            scene_sets[dataset, split] = {e.scene_id for e in episodes}
            gt = load_gt(out / dataset / split / f"{split}_gt.json.gz")
            assert set(gt) == {str(e.episode_id) for e in episodes}
            for e in episodes:
                lo, hi = SMOKE.r2r_geodesic_m if dataset == "R2R_CE" else SMOKE.rxr_geodesic_m
                assert lo <= e.geodesic_distance <= hi
                final = np.array(gt[str(e.episode_id)]["locations"][-1])
                assert np.linalg.norm(final[[0, 2]] - np.array(e.goals[0].position)[[0, 2]]) <= 0.25
                assert gt[str(e.episode_id)]["actions"][-1] == 0
    for dataset in ("R2R_CE", "RxR_CE"):
        assert scene_sets[dataset, "val_seen"] <= scene_sets[dataset, "train"]
        assert not scene_sets[dataset, "val_unseen"] & scene_sets[dataset, "train"]
        assert not scene_sets[dataset, "test"] & (scene_sets[dataset, "train"] | scene_sets[dataset, "val_unseen"])
    assert set(manifest["counts"]) == {f"{d}/{s}" for d in ("R2R_CE", "RxR_CE") for s in bm.SPLITS}


def test_goals_are_not_given_away_by_the_start(built):
    out, _ = built
    episodes, _ = load_dataset(out / "R2R_CE" / "train" / "train.json.gz")
    goals_by_start = {}
    for e in episodes:
        goals_by_start.setdefault((e.scene_id, tuple(e.start_position)), set()).add(tuple(e.goals[0].position))
    assert max(len(g) for g in goals_by_start.values()) >= 3
    # Three instructions per path, with different wording.
    by_path = {}
    for e in episodes:
        by_path.setdefault(e.trajectory_id, set()).add(e.instruction.instruction_text)
    assert all(len(texts) >= 2 for texts in by_path.values())


def test_killed_build_leaves_no_half_written_split(tmp_path, monkeypatch):
    calls = {"n": 0}
    real = bm.save_gt

    def dying_save_gt(path, gt):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt("killed")
        real(path, gt)

    monkeypatch.setattr(bm, "save_gt", dying_save_gt)
    with pytest.raises(KeyboardInterrupt):
        build_benchmark(SMOKE, tmp_path, progress=False)
    assert not (tmp_path / "manifest.json").exists()
    for split_dir in (tmp_path / "R2R_CE").iterdir():
        names = {p.name for p in split_dir.iterdir()}
        assert names == {f"{split_dir.name}.json.gz", f"{split_dir.name}_gt.json.gz"}
    # Building again completes and matches a clean build.
    monkeypatch.setattr(bm, "save_gt", real)
    manifest = build_benchmark(SMOKE, tmp_path, progress=False)
    assert json.loads((tmp_path / "manifest.json").read_text()) == manifest


def test_config_validation():
    with pytest.raises(ConfigError, match="r2r_geodesic_m"):
        BenchmarkConfig(r2r_geodesic_m=(10.0, 5.0))
    with pytest.raises(ConfigError, match="profile"):
        BenchmarkConfig.for_profile("huge")
