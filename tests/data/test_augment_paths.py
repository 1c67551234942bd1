import gzip

import numpy as np
import pytest

from dgnav.data.augment_paths import AugmentPathsConfig, _scene_paths, augmented_paths, benchmark_config, used_pairs
from dgnav.data.benchmark import BenchmarkConfig
from dgnav.data.episode import episodes_by_path
from dgnav.data.store import Benchmark
from dgnav.errors import ConfigError


def test_benchmark_config_is_read_back_from_the_manifest(smoke_benchmark):
    assert benchmark_config(Benchmark(smoke_benchmark[0])) == BenchmarkConfig.for_profile("smoke")


@pytest.mark.slow
def test_augmented_paths_are_new_train_house_paths_with_instructions(smoke_benchmark, tmp_path):
    bench = Benchmark(smoke_benchmark[0])
    cfg = AugmentPathsConfig(paths_per_scene=3, instructions_per_path=2, seed=1)
    episodes = augmented_paths(bench.root, "R2R_CE", tmp_path / "a.json.gz", cfg, progress=False)
    by_path = episodes_by_path(episodes)
    train_houses = set(bench.scene_ids("train"))
    assert 3 < len(by_path) <= 3 * len(train_houses) and all(len(g) == 2 for g in by_path.values())
    assert {e.scene_id for e in episodes} == train_houses  # never a val_unseen or test house
    assert all(str(e.episode_id).startswith(f"{e.trajectory_id}_") and str(e.trajectory_id).startswith("aug")
               for e in episodes)
    lo, hi = benchmark_config(bench).r2r_geodesic_m
    used = used_pairs(bench, "R2R_CE")
    assert sum(map(len, used.values())) == len(episodes_by_path(bench.episodes("R2R_CE", "train"))) + \
        len(episodes_by_path(bench.episodes("R2R_CE", "val_seen")))
    for group in by_path.values():
        e = group[0]
        graph = bench.navgraph(e.scene_id)
        pair = (graph.nearest_node(e.start_xy), graph.nearest_node(e.goal_xy))
        assert pair not in used[e.scene_id]  # not a train or val_seen path
        assert lo <= e.geodesic_distance_m <= hi
        assert np.allclose(e.reference_path_xy[0], e.start_xy) and np.allclose(e.reference_path_xy[-1], e.goal_xy)
        texts = [g.instruction.instruction_text for g in group]
        assert len(set(texts)) == 2 and all(len(g.instruction.instruction_tokens) > 5 for g in group)
    # reproducible: the same benchmark and config give the same file
    again = augmented_paths(bench.root, "R2R_CE", tmp_path / "b.json.gz", cfg, progress=False)
    assert [e.to_dict() for e in again] == [e.to_dict() for e in episodes]
    a, b = (gzip.decompress((tmp_path / name).read_bytes()) for name in ("a.json.gz", "b.json.gz"))
    assert a == b
    # reused when made with the same config; an error with another
    assert [e.to_dict() for e in augmented_paths(bench.root, "R2R_CE", tmp_path / "a.json.gz", cfg)] == \
        [e.to_dict() for e in episodes]
    with pytest.raises(ConfigError, match="another benchmark or config"):
        augmented_paths(bench.root, "R2R_CE", tmp_path / "a.json.gz", AugmentPathsConfig(paths_per_scene=4))


def test_augmented_paths_refuse_rxr_and_bad_configs(smoke_benchmark, tmp_path):
    with pytest.raises(ConfigError, match="only"):
        augmented_paths(smoke_benchmark[0], "RxR_CE", tmp_path / "a.json.gz")
    with pytest.raises(ConfigError, match="paths_per_scene"):
        AugmentPathsConfig(paths_per_scene=0)
    assert not (tmp_path / "a.json.gz").exists()


def test_instructions_per_path_must_be_at_least_one():
    with pytest.raises(ConfigError, match="instructions_per_path"):
        AugmentPathsConfig(instructions_per_path=0)


def test_the_augmentation_seed_changes_the_sampled_paths(smoke_benchmark):
    """The config's seed is part of each house's sampling stream: seeds 0 and 1 give other paths
    in the same house, the same seed the same paths."""
    bench = Benchmark(smoke_benchmark[0])
    scene = bench.scene_ids("train")[0]

    def starts(seed):
        records = _scene_paths((str(bench.root), "R2R_CE", 0, scene, set(),
                                AugmentPathsConfig(paths_per_scene=2, instructions_per_path=1, seed=seed)))
        return [(r.start_xy, r.goal_xy) for r in records]

    first = starts(0)
    assert first and first == starts(0) and first != starts(1)


def test_an_episodes_file_without_its_meta_is_made_again(smoke_benchmark, tmp_path):
    """The meta is written last, so an episodes file without one is a torn write: it is made
    again, not read (nor trusted)."""
    out = tmp_path / "aug.json.gz"
    out.write_bytes(b"torn")
    cfg = AugmentPathsConfig(paths_per_scene=1, instructions_per_path=1)
    episodes = augmented_paths(smoke_benchmark[0], "R2R_CE", out, cfg, progress=False)
    assert episodes and (tmp_path / "aug.meta.json").exists()
    assert [e.to_dict() for e in augmented_paths(smoke_benchmark[0], "R2R_CE", out, cfg)] == \
        [e.to_dict() for e in episodes]  # and now reused
