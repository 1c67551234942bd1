import shutil

import pytest

from dgnav.train.pipeline import RunPaths, stage_a_samples


@pytest.mark.slow
def test_stage_a_adds_augmented_rollouts_with_paraphrases_pointer_targets_and_relabels(smoke_benchmark, models,
                                                                                       tmp_path):
    run = tmp_path / "smoke"
    run.mkdir()
    (run / "benchmark").symlink_to(smoke_benchmark[0])
    for name, model in (("waypoints/predictor.pt", models[0]), ("view_encoder/view_encoder.pt", models[1])):
        (run / name).parent.mkdir()
        shutil.copy(model, run / name)
    paths = RunPaths("smoke", root=tmp_path)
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
