import numpy as np
import pytest
import torch

from dgnav.checkpoint import load_checkpoint
from dgnav.data.store import Benchmark
from dgnav.errors import ConfigError, DatasetError, DgnavError
from dgnav.mapping.heatmap import ground_truth_heatmap
from dgnav.mapping.waypoint_data import WaypointDataConfig, generate_pairs, load_pairs, sample_poses
from dgnav.mapping.waypoints import WaypointPredictorConfig, load_predictor
from dgnav.sim.world import WorldConfig
from dgnav.train.waypoints import WaypointTrainConfig, train_waypoint_predictor

TINY = WaypointDataConfig(poses_per_scene=6, input_px=8, world=WorldConfig(resolution_px=16))
MODEL = WaypointPredictorConfig(hidden=16, heads=2, input_px=8, layers=1)


def count_updates(monkeypatch) -> dict:
    """Counts of the mini-batch losses ("updates") and epoch reports ("epochs") that
    train_waypoint_predictor's calls make from now on."""
    import dgnav.train.waypoints as tw

    real, counts = tw.fit, {"updates": 0, "epochs": 0}

    def counting_fit(model, n_samples, batch_loss, evaluate, *args, **kwargs):
        def loss(idx):
            counts["updates"] += 1
            return batch_loss(idx)

        def report():
            counts["epochs"] += 1
            return evaluate()

        return real(model, n_samples, loss, report, *args, **kwargs)

    monkeypatch.setattr(tw, "fit", counting_fit)
    return counts


@pytest.fixture(scope="module")
def pairs(smoke_benchmark, tmp_path_factory):
    root, _ = smoke_benchmark
    out = tmp_path_factory.mktemp("pairs")
    return root, generate_pairs(root, "train", out / "train.npz", TINY, progress=False), \
        generate_pairs(root, "val_unseen", out / "val.npz", TINY, progress=False)


def test_pairs_hold_rendered_depth_and_ground_truth_heatmaps(pairs):
    root, train_path, _ = pairs
    p = load_pairs(train_path)
    bench = Benchmark(root)
    n = 6 * len(bench.scene_ids("train"))
    assert p["depth"].shape == (n, 12, 8, 8) and p["heatmap"].shape == (n, 120, 12)
    assert np.all(p["depth"] > 0)
    k = 3
    scene = str(p["scene_ids"][p["scene"][k]])
    x, y, h = p["pose"][k].astype(float)
    expected = ground_truth_heatmap(bench.navmesh(scene), bench.navgraph(scene), (x, y), h)
    assert np.allclose(p["heatmap"][k], expected, atol=0.01)
    assert np.isfinite(p["targets"][k, :, 0]).sum() >= 1


def test_pairs_are_reused_when_the_config_matches(pairs, tmp_path):
    root, train_path, _ = pairs
    before = train_path.stat().st_mtime_ns
    assert generate_pairs(root, "train", train_path, TINY, progress=False) == train_path
    assert train_path.stat().st_mtime_ns == before


def test_sample_poses_are_navigable(smoke_benchmark):
    bench = Benchmark(smoke_benchmark[0])
    scene = bench.scene_ids("val_unseen")[0]
    poses = sample_poses(bench, scene, 20, 0.3, np.random.default_rng(0))
    assert all(bench.navmesh(scene).is_navigable(p[:2]) for p in poses)


def test_missing_pairs_and_benchmark_raise(tmp_path):
    with pytest.raises(DatasetError, match="no waypoint pairs"):
        load_pairs(tmp_path / "none.npz")
    with pytest.raises(DatasetError, match="manifest"):
        generate_pairs(tmp_path, "train", tmp_path / "x.npz", TINY, progress=False)


def test_train_checkpoints_resume_and_reload(pairs, tmp_path):
    _, train_path, val_path = pairs
    cfg = WaypointTrainConfig(epochs=2, batch_size=4, model=MODEL)
    history = train_waypoint_predictor(train_path, val_path, tmp_path, cfg, progress=False)
    assert [r["epoch"] for r in history["epochs"]] == [1, 2]
    assert {"val_matched_frac", "val_error_m", "val_candidates", "train_loss"} <= set(history["epochs"][-1])
    assert (tmp_path / "history.json").exists() and (tmp_path / "predictor.pt").exists()
    import json

    lines = [json.loads(x) for x in (tmp_path / "metrics.jsonl").read_text().splitlines()]
    assert [x["step"] for x in lines] == [1, 2] and "val_matched_frac" in lines[0]
    assert any((tmp_path / "tensorboard").iterdir())  # TensorBoard event file
    # another config in the same folder is refused
    with pytest.raises(ConfigError, match=r"another training config or on other data \(differs at batch_size, lr\)"):
        train_waypoint_predictor(train_path, val_path, tmp_path, WaypointTrainConfig(epochs=2, lr=0.1, model=MODEL),
                                 progress=False)
    # pairs made from other houses: not taken for this run
    with pytest.raises(ConfigError, match=r"other data \(differs at data.train\)"):
        train_waypoint_predictor(val_path, val_path, tmp_path, cfg, progress=False)
    model = load_predictor(tmp_path / "predictor.pt")
    d = torch.from_numpy(load_pairs(val_path)["depth"][:2].astype(np.float32))
    again = load_predictor(tmp_path / "predictor.pt")
    assert torch.equal(model(d), again(d))


def test_a_killed_run_resumes_to_the_same_model(pairs, tmp_path, monkeypatch):
    _, train_path, val_path = pairs
    cfg = WaypointTrainConfig(epochs=3, batch_size=4, model=MODEL)
    counts = count_updates(monkeypatch)
    straight = train_waypoint_predictor(train_path, val_path, tmp_path / "a", cfg, progress=False)
    per_epoch = -(-len(load_pairs(train_path)["depth"]) // 4)
    assert counts == {"updates": 3 * per_epoch, "epochs": 3}

    import dgnav.checkpoint as tw

    real, calls = tw.save_checkpoint, []

    def dies_after_two_epochs(path, ckpt):
        calls.append(path)
        if len(calls) > 2:
            raise KeyboardInterrupt
        real(path, ckpt)

    monkeypatch.setattr(tw, "save_checkpoint", dies_after_two_epochs)
    with pytest.raises(KeyboardInterrupt):
        train_waypoint_predictor(train_path, val_path, tmp_path / "b", cfg, progress=False)
    monkeypatch.setattr(tw, "save_checkpoint", real)
    assert load_checkpoint(tmp_path / "b" / "last.pt")["step"] == 2
    counts.update(updates=0, epochs=0)
    resumed = train_waypoint_predictor(train_path, val_path, tmp_path / "b", cfg, progress=False)
    # it started from epoch 2's checkpoint: one epoch trained (a run that ignored last.pt and trained
    # all three would end at the same weights, training being deterministic)
    assert counts == {"updates": per_epoch, "epochs": 1}
    assert [r["epoch"] for r in resumed["epochs"]] == [1, 2, 3]
    import json

    logged = [json.loads(x)["step"] for x in (tmp_path / "b" / "metrics.jsonl").read_text().splitlines()]
    assert logged == [1, 2, 3]  # the killed run logged epochs 1-2, the resumed one epoch 3 alone
    assert resumed["epochs"][-1]["train_loss"] == pytest.approx(straight["epochs"][-1]["train_loss"])
    a = load_checkpoint(tmp_path / "a" / "predictor.pt")["model"]
    b = load_checkpoint(tmp_path / "b" / "predictor.pt")["model"]
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_load_predictor_rejects_other_files(tmp_path):
    with pytest.raises(DgnavError, match="no checkpoint"):
        load_predictor(tmp_path / "none.pt")
    (tmp_path / "bad.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(DgnavError, match="unreadable"):
        load_predictor(tmp_path / "bad.pt")
