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


def test_config_bounds():
    """At least one train house; every geodesic range 0 < lo < hi; at least one instruction per path
    and one path per hub; counts >= 0 (0 paths of a style is allowed)."""
    for bad, field in (({"train_scenes": 0}, "train_scenes"), ({"rxr_geodesic_m": (0.0, 5.0)}, "rxr_geodesic_m"),
                       ({"r2r_geodesic_m": (-1.0, 5.0)}, "r2r_geodesic_m"),
                       ({"r2r_instructions_per_path": 0}, "r2r_instructions_per_path"),
                       ({"r2r_unseen_instructions_per_path": 0}, "r2r_unseen_instructions_per_path"),
                       ({"paths_per_hub": 0}, "paths_per_hub"), ({"test_scenes": -1}, "test_scenes"),
                       # a negative radius built a benchmark whose own files then failed to load
                       ({"goal_radius_m": -1.0}, "goal_radius_m > 0"), ({"goal_radius_m": 0.0}, "goal_radius_m > 0"),
                       ({"max_follow_steps": 0}, "max_follow_steps >= 1"),
                       ({"train_scenes": 1.5}, r"BenchmarkConfig.train_scenes must be int, got 1.5"),
                       ({"r2r_unseen_paths": True}, r"BenchmarkConfig.r2r_unseen_paths must be int"),
                       ({"goal_radius_m": float("nan")}, "BenchmarkConfig.goal_radius_m must be a finite number"),
                       ({"seed": "0"}, "BenchmarkConfig.seed must be int")):
        with pytest.raises(ConfigError, match=field):
            BenchmarkConfig(**bad)
    assert BenchmarkConfig(rxr_train_paths=0, test_scenes=0).rxr_train_paths == 0


def test_scene_seeds_of_splits_and_build_seeds_never_overlap():
    """Seed s, split offset o (train 0, val_unseen 10 000, test 20 000): houses s * 100 000 + o + k."""
    cfg = BenchmarkConfig(seed=1, train_scenes=2, val_unseen_scenes=3, test_scenes=1)
    assert cfg.scene_seeds("train") == [100_000, 100_001]
    assert cfg.scene_seeds("val_unseen") == [110_000, 110_001, 110_002] and cfg.scene_seeds("test") == [120_000]
    assert not set(BenchmarkConfig(seed=0).scene_seeds("train")) & set(cfg.scene_seeds("train"))


def _path_record(split, texts, actions=(2, 1, 1, 3, 1, 0), scene="house_000000"):
    return bm._PathRecord(split, "r2r", scene, (1.0, 2.0), 0.0, (4.0, 2.0), ((1.0, 2.0), (4.0, 2.0)), 3.0,
                          tuple(texts), ((1.0, 2.0), (4.0, 2.0)), tuple(actions), 7)


def test_episodes_of_number_paths_and_episodes_from_one_and_count_forward_steps():
    """Trajectory k (from 1) holds one episode per text, numbered on across paths; with a prefix the ids
    are strings "<prefix>k" and "<prefix>k_n"; forward_steps counts the MOVE_FORWARD (1) actions."""
    from dgnav.data.vocab import Vocab

    records = [_path_record("train", ["go left", "turn left"]), _path_record("train", ["stop"], actions=(1, 0))]
    vocab = Vocab.build(["go left", "turn left", "stop"])
    episodes, gt = bm.episodes_of(records, vocab, 3.0)
    assert [(e.episode_id, e.trajectory_id) for e in episodes] == [(1, 1), (2, 1), (3, 2)]
    assert [gt[k]["forward_steps"] for k in ("1", "2", "3")] == [3, 3, 1] and gt["1"]["actions"] == [2, 1, 1, 3, 1, 0]
    assert gt["1"]["locations"] == [[1.0, 0.0, -2.0], [4.0, 0.0, -2.0]]  # Habitat's [x, height, -y]
    assert episodes[0].info == {"start_hub": 7} and episodes[0].goals[0].radius == 3.0
    aug, aug_gt = bm.episodes_of(records, vocab, 3.0, id_prefix="aug")
    assert [(e.episode_id, e.trajectory_id) for e in aug] == [("aug1_1", "aug1"), ("aug1_2", "aug1"),
                                                              ("aug2_3", "aug2")]
    assert set(aug_gt) == {"aug1_1", "aug1_2", "aug2_3"}


def test_the_vocabulary_is_the_train_splits_words_only(tmp_path, monkeypatch):
    """Every split's file carries the vocabulary of the train instructions: a word only a val_unseen
    instruction uses is unknown (1), as in R2R-CE."""
    records = [_path_record("train", ["turn left", "walk ahead"]), _path_record("val_seen", ["turn left"]),
               _path_record("val_unseen", ["pass the zebra"], scene="house_010000")]
    scene = {"spec": "{}", "graph": "{}", "scene_id": "house_000000"}
    monkeypatch.setattr(bm, "run_scene_jobs", lambda fn, jobs, workers, desc, progress: [(scene, records)])
    cfg = BenchmarkConfig(train_scenes=1, val_unseen_scenes=1, test_scenes=0)
    manifest = build_benchmark(cfg, tmp_path, progress=False)
    assert manifest["counts"]["R2R_CE/train"] == 2 and manifest["counts"]["R2R_CE/val_unseen"] == 1
    episodes, vocab = load_dataset(tmp_path / "R2R_CE" / "val_unseen" / "val_unseen.json.gz")
    assert vocab["word_list"] == ["<PAD>", "<UNK>", "ahead", "left", "turn", "walk"]
    assert list(episodes[0].instruction.instruction_tokens) == [1, 1, 1]  # pass the zebra: all unknown
    assert manifest["scenes"] == {"train": ["house_000000"], "val_unseen": ["house_010000"], "test": []}


def test_each_split_of_a_house_gets_its_paths_and_instruction_counts(monkeypatch):
    """A train house serves train and val_seen (R2R: r2r_instructions_per_path each), an unseen house
    val_unseen or test (R2R: r2r_unseen_instructions_per_path); RxR paths have one instruction."""
    from types import SimpleNamespace

    asked = []

    def path_records(spec, nav, graph, rng, split, style, n, n_instr, cfg, exclude):
        asked.append((split, style, n, n_instr))
        return []

    fake = SimpleNamespace(to_json=lambda: "{}", scene_id="house_x")
    monkeypatch.setattr(bm, "generate_house", lambda seed: fake)
    monkeypatch.setattr(bm.NavMesh, "from_scene", staticmethod(lambda spec: None))
    monkeypatch.setattr(bm, "build_navgraph", lambda spec, nav: fake)
    monkeypatch.setattr(bm, "path_records", path_records)
    cfg = BenchmarkConfig(r2r_train_paths=5, r2r_val_seen_paths=2, r2r_unseen_paths=4, r2r_instructions_per_path=3,
                          r2r_unseen_instructions_per_path=1, rxr_train_paths=6, rxr_val_seen_paths=1,
                          rxr_unseen_paths=7)
    for role in ("train", "val_unseen", "test"):
        bm._build_scene((0, role, cfg))
    assert asked == [("train", "r2r", 5, 3), ("val_seen", "r2r", 2, 3), ("train", "rxr", 6, 1),
                     ("val_seen", "rxr", 1, 1), ("val_unseen", "r2r", 4, 1), ("val_unseen", "rxr", 7, 1),
                     ("test", "r2r", 4, 1), ("test", "rxr", 7, 1)]
