from dataclasses import replace

import numpy as np
import pytest

from dgnav.data.store import Benchmark
from dgnav.errors import ConfigError, DatasetError
from dgnav.train.offline import CollectConfig, collect_rollouts, load_rollouts, one_per_instruction


def test_collection_is_per_path_sharded_resumable_and_labelled(smoke_benchmark, models, tmp_path):
    root = smoke_benchmark[0]
    cfg = CollectConfig(split="val_unseen", max_paths=3, shard_size=2, rollouts_per_path=2,
                        max_planning_steps=3, teacher="ndtw")
    paths = collect_rollouts(root, tmp_path, *models, cfg, progress=False)
    assert [p.name for p in paths] == ["shard_00000.pt", "shard_00001.pt"]
    before = paths[0].stat().st_mtime_ns
    paths[1].unlink()  # as if killed before the last shard
    again = collect_rollouts(root, tmp_path, *models, cfg, progress=False)
    assert again == paths and paths[1].exists() and paths[0].stat().st_mtime_ns == before
    rollouts = load_rollouts(paths)
    assert len(rollouts) == 6 and [r["rollout"] for r in rollouts[:2]] == [0, 1]
    episodes = Benchmark(root).episodes("R2R_CE", "val_unseen")
    path_ids = list(dict.fromkeys(str(e.trajectory_id) for e in episodes))[:3]
    assert [r["trajectory_id"] for r in rollouts] == [t for t in path_ids for _ in range(2)]
    for r in rollouts:  # each rollout holds all its path's instructions (R2R: three)
        mine = [e for e in episodes if str(e.trajectory_id) == r["trajectory_id"]]
        assert r["episode_ids"] == [str(e.episode_id) for e in mine] and len(mine) == 3
        assert r["instructions"] == [e.instruction.instruction_text for e in mine]
    val = one_per_instruction(rollouts[:2])  # validation pairs each rollout with each instruction
    assert [v["episode_id"] for v in val] == rollouts[0]["episode_ids"] * 2
    assert all(len(v["instructions"]) == 1 and v["records"] is rollouts[k // 3]["records"] for k, v in enumerate(val))
    for r in rollouts:
        assert r["views"].shape[1:] == (12, 8) and len(r["views"]) >= len(r["records"])
        assert len(r["records"]) >= 1 and all(rec.label >= 0 for rec in r["records"])
        assert r["records"][0].num_visited == 1
    with pytest.raises(ConfigError, match=r"another config.*\(differs at config.max_planning_steps, "
                                          r"config.rollouts_per_path, config.shard_size, config.teacher\)"):
        collect_rollouts(root, tmp_path, *models, CollectConfig(split="val_unseen", max_paths=3), progress=False)
    paths[1].unlink()
    with pytest.raises(DatasetError, match="missing rollout shard"):
        load_rollouts(paths)


def test_a_collection_depends_on_its_splits_episodes(smoke_benchmark, models, tmp_path):
    import shutil

    from dgnav.data.episode import load_dataset, save_episodes
    from dgnav.train.offline import collection_meta

    root = tmp_path / "bench"
    shutil.copytree(smoke_benchmark[0], root)
    cfg = CollectConfig(split="train")
    before = collection_meta(cfg, root, *models)
    assert set(before["episodes"]) == {"train.json.gz", "train_gt.json.gz"}
    split = Benchmark(root).split_path("R2R_CE", "val_unseen")
    save_episodes(split, load_dataset(split)[0][::-1])  # another split changed: the train collection holds
    assert collection_meta(cfg, root, *models) == before
    split = Benchmark(root).split_path("R2R_CE", "train")
    save_episodes(split, load_dataset(split)[0][::-1])
    assert collection_meta(cfg, root, *models) != before


def test_a_collection_can_roll_out_the_episodes_of_a_file(smoke_benchmark, models, tmp_path):
    from dgnav.data.episode import load_dataset, save_episodes
    from dgnav.train.offline import collection_meta

    root = smoke_benchmark[0]
    bench = Benchmark(root)
    assert "episodes_file" not in collection_meta(CollectConfig(), root, *models)["config"]  # old fingerprints hold
    episodes, vocab = load_dataset(bench.split_path("R2R_CE", "train"))
    mine = [replace(e, episode_id=f"x{e.episode_id}", trajectory_id=f"x{e.trajectory_id}") for e in episodes[:3]]
    save_episodes(tmp_path / "mine.json.gz", mine, vocab)
    cfg = CollectConfig(max_paths=1, max_planning_steps=3, episodes_file=str(tmp_path / "mine.json.gz"))
    assert set(collection_meta(cfg, root, *models)["episodes"]) == {"mine.json.gz"}
    rollouts = load_rollouts(collect_rollouts(root, tmp_path / "out", *models, cfg, progress=False))
    assert [r["episode_ids"] for r in rollouts] == [[str(e.episode_id) for e in mine]]
    assert rollouts[0]["records"] and all(rec.label >= 0 for rec in rollouts[0]["records"])
    elsewhere = [replace(mine[0], scene_id=bench.scene_ids("val_unseen")[0])]
    save_episodes(tmp_path / "elsewhere.json.gz", elsewhere, vocab)
    with pytest.raises(DatasetError, match=r"elsewhere.json.gz: episode x\d+: scene_id .* not a train house"):
        collect_rollouts(root, tmp_path / "out2", *models,
                         replace(cfg, episodes_file=str(tmp_path / "elsewhere.json.gz")), progress=False)
    with pytest.raises(ConfigError, match="teacher 'spl'"):
        CollectConfig(teacher="ndtw", episodes_file="a.json.gz")


def test_rollouts_keep_positions_for_thesub_instruction_targets(smoke_benchmark, models, tmp_path):
    from dgnav.data.augment import generated_paraphrases
    from dgnav.train.stage_a_data import sub_instruction_targets

    root = smoke_benchmark[0]
    bench = Benchmark(root)
    cfg = CollectConfig(split="train", max_paths=2, max_planning_steps=4)
    rollouts = load_rollouts(collect_rollouts(root, tmp_path, *models, cfg, progress=False))
    episodes = {str(e.episode_id): e for e in bench.episodes("R2R_CE", "train")}
    generated = generated_paraphrases(bench, "R2R_CE", [episodes[r["episode_id"]] for r in rollouts], 2)
    subs = sub_instruction_targets(tmp_path, bench, "R2R_CE", rollouts, generated, 0)
    assert len(subs) == 4 and all(a.shape == (len(g.sub_instructions), 3) for gs in generated.values()
                                  for g in gs for a in [subs[g.text]])
    for r in rollouts:
        path = episodes[r["episode_id"]].reference_path_xy
        length = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
        assert r["progress_m"][0] == pytest.approx(0.0, abs=0.3)  # the start
        assert all(0.0 <= p <= length + 1e-6 for p in r["progress_m"])
        assert len(r["progress_m"]) == len(r["records"])
    for rec in rollouts[0]["records"]:
        rec.position_xy = None  # as in shards recorded before positions were kept
    with pytest.raises(DatasetError, match="without the agent's positions"):
        sub_instruction_targets(tmp_path, bench, "R2R_CE", rollouts, generated, 0)


def test_collect_config_bounds():
    """At least one rollout per path and one path (None: all); deviation_p a probability, 1 included."""
    for bad, field in (({"rollouts_per_path": 0}, "rollouts_per_path"), ({"shard_size": 0}, "shard_size"),
                       ({"max_paths": 0}, "max_paths"), ({"deviation_p": 1.5}, "deviation_p"),
                       ({"teacher": "oracle"}, "teacher")):
        with pytest.raises(ConfigError, match=field):
            CollectConfig(**bad)
    assert CollectConfig(deviation_p=1.0, max_paths=1).deviation_p == 1.0


def test_one_per_instruction_pairs_each_rollout_with_each_of_its_paths_instructions():
    """Validation: one entry per (rollout, instruction), naming only that instruction's episode;
    records and views are shared, not copied."""
    records, views = [object()], np.zeros((1, 12, 2), np.float32)
    rollouts = [{"episode_id": "1", "trajectory_id": "t", "episode_ids": ["1", "2"], "instructions": ["a", "b"],
                 "records": records, "views": views, "rollout": 0},
                {"episode_id": "3", "trajectory_id": "u", "episode_ids": ["3"], "instructions": ["c"],
                 "records": [], "views": views, "rollout": 0}]
    val = one_per_instruction(rollouts)
    assert [(v["episode_id"], v["episode_ids"], v["instructions"]) for v in val] == [
        ("1", ["1"], ["a"]), ("2", ["2"], ["b"]), ("3", ["3"], ["c"])]
    assert val[1]["records"] is records and val[1]["views"] is views and val[1]["trajectory_id"] == "t"
    assert rollouts[0]["episode_ids"] == ["1", "2"]  # the rollouts themselves are left as they were


def test_the_first_rollout_of_each_path_never_deviates(smoke_benchmark, models, tmp_path, monkeypatch):
    """Rollout 0 follows the teacher exactly (deviation 0); rollouts 1.. deviate with deviation_p."""
    import dgnav.train.offline as offline

    asked = []
    real = offline.RecordingTeacher

    def recording(teacher, encoder, deviation_p, rng):
        asked.append(deviation_p)
        return real(teacher, encoder, deviation_p, rng)

    monkeypatch.setattr(offline, "RecordingTeacher", recording)
    cfg = CollectConfig(split="val_unseen", max_paths=2, rollouts_per_path=3, max_planning_steps=1, deviation_p=0.7)
    collect_rollouts(smoke_benchmark[0], tmp_path, *models, cfg, progress=False)
    assert asked == [0.0, 0.7, 0.7] * 2
