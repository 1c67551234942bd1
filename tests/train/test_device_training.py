"""Training and evaluation with the device as a parameter (the CPU always, CUDA where torch sees
one), and the default device leaving CPU training bit-identical."""

import math

import numpy as np
import pytest
import torch

from dgnav.checkpoint import save_checkpoint
from dgnav.devices import OnDevice, module_device
from dgnav.eval.evaluate import EvalConfig, Models, evaluate
from dgnav.eval.records import read_records
from dgnav.mapping.waypoints import WaypointPredictor, WaypointPredictorConfig, load_predictor
from dgnav.model.policy import DGNavPlanner, PlannerConfig, load_planner
from dgnav.model.view_encoder import ViewEncoder, ViewEncoderConfig, load_view_encoder
from dgnav.train.stage_a_training import PlannerTrainConfig, train_planner
from dgnav.train.step_metrics import evaluate_steps
from dgnav.train.step_samples import StepSamples
from dgnav.train.synthetic import SyntheticShape, synthetic_rollouts

DEVICES = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])
PLANNER = PlannerConfig(hidden=32, heads=4, graph_layers=1, text_layers=1, pano_layers=1, view_dim=8, dropout=0.1,
                        geo_dropout_p=0.3)
SHAPE = SyntheticShape(rollouts=8, steps=4, ghosts=4, words=6, view_dim=8)


@pytest.fixture(autouse=True)
def one_thread():
    """One torch thread: tiny models on 2 shared cores run far faster so (and bit-identity holds either way)."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def samples(seed: int = 0) -> StepSamples:
    rollouts, words = synthetic_rollouts(SHAPE, seed)
    return StepSamples(rollouts, words)


def train(out, **device) -> dict:
    """The trained planner's weights after 2 epochs of 4 updates (dropout and geometric dropout on)."""
    cfg = PlannerTrainConfig(epochs=2, rollouts_per_batch=2, lr=1e-3, planner=PLANNER)
    train_planner(samples(), samples(1), out, cfg, progress=False, **device)
    return load_planner(out / "planner.pt").state_dict()


def test_the_default_device_trains_the_same_weights_as_the_cpu(tmp_path, monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)  # "auto" must then be the CPU
    unset = train(tmp_path / "unset")
    for name, device in (("cpu", "cpu"), ("auto", "auto"), ("torch", torch.device("cpu"))):
        same = train(tmp_path / name, device=device)
        assert same.keys() == unset.keys()
        assert all(torch.equal(same[k], unset[k]) for k in unset), name  # bit-identical, not close
    assert not torch.equal(unset["stop_token"], torch.zeros_like(unset["stop_token"]))  # it did train


@pytest.mark.parametrize("device", DEVICES)
def test_a_planner_update_and_an_evaluation_step_on(device, smoke_benchmark, tmp_path):
    device = torch.device(device)
    # training: Stage A updates on the device, a checkpoint that loads there
    history = train_planner(samples(), samples(1), tmp_path / "planner",
                            PlannerTrainConfig(epochs=1, rollouts_per_batch=4, planner=PLANNER), progress=False,
                            device=device)
    row = history["epochs"][-1]
    assert math.isfinite(row["train_loss"]) and math.isfinite(row["val_loss"])
    planner = load_planner(tmp_path / "planner" / "planner.pt", device)
    assert module_device(planner).type == device.type and not planner.training
    val = samples(1).to(device)
    assert evaluate_steps(planner, val)["loss"] == pytest.approx(row["val_loss"], rel=1e-5)

    # evaluation: episodes in lock-step, rendering on the CPU, every model on the device
    torch.manual_seed(0)
    wp_cfg = WaypointPredictorConfig(hidden=16, heads=2, layers=1)
    ve_cfg = ViewEncoderConfig(channels=(4,), feature_dim=8)
    save_checkpoint(tmp_path / "wp.pt", {"kind": "waypoint_predictor", "model": WaypointPredictor(wp_cfg).state_dict(),
                                         "model_config": wp_cfg.to_dict(), "step": 0})
    save_checkpoint(tmp_path / "ve.pt", {"kind": "view_encoder", "model": ViewEncoder(ve_cfg).state_dict(),
                                         "model_config": ve_cfg.to_dict(), "step": 0})
    predictor, encoder = load_predictor(tmp_path / "wp.pt", device), load_view_encoder(tmp_path / "ve.pt", device)
    assert module_device(predictor).type == module_device(encoder).type == device.type
    rng = np.random.default_rng(0)
    models = Models(lambda scene_id: predictor, encoder, OnDevice(planner),
                    lambda texts: [rng.normal(size=(8, 384)).astype(np.float32) for _ in texts])
    summary = evaluate(smoke_benchmark[0], tmp_path / "eval", EvalConfig(max_episodes=2, max_planning_steps=3),
                       models, progress=False, lockstep=2)
    records = read_records(tmp_path / "eval" / "records.jsonl")
    assert summary["episodes"] == len(records) == 2
    assert all(1 <= r["planning_steps"] <= 3 for r in records)
    assert all(0.0 <= p <= 1.0 for r in records for p in r["stop_probs"])


def test_no_model_makes_a_cpu_tensor_of_its_own():
    """On PyTorch's meta device (shapes only, no data) any tensor a forward made on the CPU by itself
    would fail to mix: the planner with every option, its Stage A batches and targets, the view
    encoder and the waypoint predictor all stay on the device they are given."""
    meta = torch.device("meta")
    cfg = PlannerConfig(hidden=32, heads=4, graph_layers=1, text_layers=1, pano_layers=1, view_dim=8,
                        metric_positions=True, node_gating=True, sub_instruction_pointer=True)
    rollouts, words = synthetic_rollouts(SyntheticShape(rollouts=4, steps=3, ghosts=3, words=5, view_dim=8))
    train = StepSamples(rollouts, words).to(meta)
    planner = DGNavPlanner(cfg).to(meta)
    inputs, labels = train.batch(range(len(train)))
    out = planner(inputs, return_maps=True)
    assert labels.device == meta and {v.device for v in out.values() if torch.is_tensor(v)} == {meta}
    assert {t.device for m in out["maps"] for t in m.values() if torch.is_tensor(t)} == {meta}
    assert train.pointer_targets([0]).device == meta
    encoder = ViewEncoder(ViewEncoderConfig(channels=(4,), feature_dim=8)).to(meta)
    assert encoder(torch.zeros(2, 16, 16, 3, dtype=torch.uint8, device=meta), torch.zeros(2, 16, 16, device=meta)) \
        .device == meta
    predictor = WaypointPredictor(WaypointPredictorConfig(hidden=16, heads=2, layers=1)).to(meta)
    assert predictor(torch.zeros(1, 12, 32, 32, device=meta)).device == meta
