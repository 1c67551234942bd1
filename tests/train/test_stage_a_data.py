import shutil

import numpy as np
import pytest

from dgnav.errors import ConfigError, DatasetError
from dgnav.model.batch import StepRecord
from dgnav.profiles import get_profile
from dgnav.run_paths import RunPaths
from dgnav.train.stage_a_data import (
    stage_a_configs,
    stage_a_fingerprint,
    stage_a_samples,
    sub_instruction_targets,
)


def smoke_run(root, smoke_benchmark, models) -> RunPaths:
    """A smoke run folder under ``root``: the benchmark and the two frozen models."""
    run = root / "smoke"
    run.mkdir()
    (run / "benchmark").symlink_to(smoke_benchmark[0])
    for name, model in (("waypoints/predictor.pt", models[0]), ("view_encoder/view_encoder.pt", models[1])):
        (run / name).parent.mkdir()
        shutil.copy(model, run / name)
    return RunPaths("smoke", root=root)


@pytest.mark.slow
def test_stage_a_adds_augmented_rollouts_with_paraphrases_pointer_targets_and_relabels(smoke_benchmark, models,
                                                                                       tmp_path):
    paths = smoke_run(tmp_path, smoke_benchmark, models)
    options = dict(workers=1, progress=False, paraphrases=2, sub_instructions=True, relabel_share=1.0)
    base, _ = stage_a_samples(paths, **options)
    train, val = stage_a_samples(paths, **options, augment_paths=2)
    n_base = sum("#relabel" not in r["episode_id"] for r in base.rollouts)
    n_aug = len(list(paths.rollouts("R2R_CE", "train_aug2").glob("shard_*.pt")))
    recorded = [r for r in train.rollouts if "#relabel" not in r["episode_id"]]
    assert n_aug >= 1 and len(recorded) > n_base
    assert [r["episode_id"] for r in recorded[:n_base]] == [r["episode_id"] for r in base.rollouts[:n_base]]
    aug = recorded[n_base:]
    assert all(r["episode_id"].startswith("aug") for r in aug)
    for i, r in enumerate(train.rollouts[:len(recorded)]):  # three instructions of its own and two paraphrases
        assert len(train.texts[i]) == 3 + 2 and len(r["progress_m"]) == len(r["records"])
    # relabelled steps of both collections, each pointing at its source rollout
    sources = [recorded[r["views_of"]]["episode_id"] for r in train.rollouts[len(recorded):]]
    assert any(s.startswith("aug") for s in sources) and any(not s.startswith("aug") for s in sources)
    assert all(r["episode_id"].split("#")[0] == s for r, s in zip(train.rollouts[len(recorded):], sources))
    base_relabels = [r["instructions"] for r in base.rollouts[n_base:]]
    assert [r["instructions"] for r in train.rollouts[len(recorded):]][:len(base_relabels)] == base_relabels
    assert (paths.rollouts("R2R_CE", "train_aug2") / "relabel_g1" / "meta.json").exists()
    assert all(not r["episode_id"].startswith("aug") for r in val.rollouts)  # validation is the benchmark's


def test_the_fingerprint_covers_augmented_paths_before_they_are_made(smoke_benchmark, models, tmp_path):
    paths = smoke_run(tmp_path, smoke_benchmark, models)
    plain = stage_a_fingerprint(paths)
    aug = stage_a_fingerprint(paths, augment_paths=2)
    assert set(plain) == {"train", "val_seen"} and aug == plain | {"train_aug2": aug["train_aug2"]}
    assert stage_a_fingerprint(paths, augment_paths=3)["train_aug3"] != aug["train_aug2"]
    assert stage_a_fingerprint(paths, seed=1, augment_paths=2)["train_aug2"] != aug["train_aug2"]
    assert not paths.rollouts("R2R_CE", "train_aug2").exists()  # known without making the paths


def test_stage_a_records_train_with_the_profiles_rollouts_and_val_seen_once_per_path():
    """train: the profile's rollouts_per_path and max_paths; val_seen: one rollout per path, at most
    val_paths; each dataset's planning budget and teacher (R2R: 15 steps, spl; RxR: 25, ndtw)."""
    quick, smoke = get_profile("quick"), get_profile("smoke")
    r2r = stage_a_configs("quick", seed=3)
    assert set(r2r) == {"train", "val_seen"} and quick.rollouts_per_path == 2
    assert (r2r["train"].split, r2r["train"].rollouts_per_path, r2r["train"].max_paths) == ("train", 2, quick.max_paths)
    assert (r2r["val_seen"].split, r2r["val_seen"].rollouts_per_path, r2r["val_seen"].max_paths) == (
        "val_seen", 1, quick.val_paths)
    assert {(c.dataset, c.max_planning_steps, c.teacher, c.seed) for c in r2r.values()} == {("R2R_CE", 15, "spl", 3)}
    rxr = stage_a_configs("smoke", "RxR_CE")
    assert {(c.dataset, c.max_planning_steps, c.teacher, c.seed) for c in rxr.values()} == {("RxR_CE", 25, "ndtw", 0)}
    assert rxr["val_seen"].max_paths == smoke.val_paths == 2


def test_the_sub_instruction_pointer_needs_paraphrases_before_anything_is_collected():
    with pytest.raises(ConfigError, match="paraphrases > 0"):
        stage_a_samples(None, sub_instructions=True, paraphrases=0)  # refused before the run folder is read


def test_sub_instruction_targets_refuse_rollouts_missing_any_position(tmp_path):
    """One record without the agent's position is enough: a DatasetError naming the folder and episode."""
    def rec(xy):
        return StepRecord(1, [], [], np.zeros((2, 7), np.float32), np.zeros((2, 2), np.float32), 0, position_xy=xy)

    rollouts = [{"episode_id": "e1", "records": [rec((0.0, 0.0))]},
                {"episode_id": "e2", "records": [rec((0.0, 0.0)), rec(None), rec((1.0, 0.0))]}]
    with pytest.raises(DatasetError, match=r"rollouts recorded without the agent's positions \(episode e2\)"):
        sub_instruction_targets(tmp_path, None, "R2R_CE", rollouts, {}, 0)

