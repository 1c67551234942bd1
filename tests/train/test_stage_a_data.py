import shutil

import pytest

from dgnav.run_paths import RunPaths
from dgnav.train.stage_a_data import stage_a_fingerprint, stage_a_samples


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
