"""Two CPU ranks under torchrun (gloo, DistributedDataParallel): disjoint shares of each batch,
identical final weights, a killed 2-rank run resumes with each rank's own RNG state (bit-identical
to an uninterrupted run), 2 ranks train what 1 process does with the same global batch, and a
batch non-finite on one rank is skipped by all."""

import json
import subprocess
import sys

import numpy as np
import pytest

SCRIPT = r'''
import json, os, sys
from pathlib import Path
import torch
from dgnav.train import distributed
from dgnav.train.loop import FitSpec, fit

distributed.setup()
torch.manual_seed(0)
out, kill_at = Path(sys.argv[1]), int(sys.argv[2])  # kill_at: die when this epoch starts (0: never)
x, y = torch.randn(40, 3), torch.randn(40, 1)
model = torch.nn.Sequential(torch.nn.Linear(3, 16), torch.nn.Dropout(0.5), torch.nn.Linear(16, 1))
seen = []

def batch_loss(idx):
    seen.extend(idx.tolist())
    return torch.nn.functional.mse_loss(model(x[idx]), y[idx])

def on_epoch_start(epoch):
    if epoch + 1 == kill_at:
        os._exit(1)  # like SIGKILL: no cleanup, last.pt of the previous epoch is all that is left

spec = FitSpec("toy", {}, {"n": 40}, epochs=3, batch_size=4, lr=0.05, weight_decay=0.0, seed=0,
               final_name="toy.pt")
history = fit(model, 40, batch_loss, lambda: {}, out, spec, progress=False, on_epoch_start=on_epoch_start)
r = distributed.rank()
(out / f"rank{r}.json").write_text(json.dumps({"seen": seen, "world": distributed.world_size(),
                                               "weights": [p.detach().tolist() for p in model.parameters()],
                                               "losses": [e["train_loss"] for e in history["epochs"]]}))
distributed.teardown()  # a rank leaving with the group up may abort at exit
'''


def _torchrun(tmp_path, out, kill_at=0):
    (tmp_path / "script.py").write_text(SCRIPT)
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2",
           str(tmp_path / "script.py"), str(out), str(kill_at)]
    return subprocess.run(cmd, timeout=240, capture_output=True, text=True)


def _ranks(out):
    return [json.loads((out / f"rank{r}.json").read_text()) for r in (0, 1)]


@pytest.mark.slow
def test_two_cpu_ranks_and_a_killed_run_resumes_bit_identically(tmp_path):
    whole = _torchrun(tmp_path, tmp_path / "whole")
    assert whole.returncode == 0, whole.stderr[-2000:]
    ranks = _ranks(tmp_path / "whole")
    assert all(r["world"] == 2 for r in ranks)
    assert len(ranks[0]["seen"]) == len(ranks[1]["seen"]) == 60  # 20 per rank per epoch
    for epoch in range(3):  # each epoch's samples are split between the ranks
        a, b = (set(r["seen"][20 * epoch:20 * (epoch + 1)]) for r in ranks)
        assert not a & b and a | b == set(range(40))
    assert ranks[0]["weights"] == ranks[1]["weights"]  # averaged gradients keep the replicas equal
    assert (tmp_path / "whole" / "toy.pt").exists() and (tmp_path / "whole" / "last.pt").exists()

    killed = _torchrun(tmp_path, tmp_path / "resumed", kill_at=3)
    assert killed.returncode != 0 and not (tmp_path / "resumed" / "toy.pt").exists()
    resumed = _torchrun(tmp_path, tmp_path / "resumed")
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    again = _ranks(tmp_path / "resumed")
    assert [len(r["seen"]) for r in again] == [20, 20]  # only the third epoch ran
    assert again[0]["losses"] == ranks[0]["losses"]  # dropout masks differ per rank and are restored per rank
    assert again[0]["weights"] == ranks[0]["weights"] == again[1]["weights"]



SAME_BATCH = r"""
import json, sys
from pathlib import Path
import torch
from dgnav.train import distributed
from dgnav.train.loop import FitSpec, fit


class Net(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.body = torch.nn.Sequential(torch.nn.Linear(3, 16), torch.nn.Tanh(), torch.nn.Linear(16, 1))
        self.spare = torch.nn.Linear(3, 3)  # in no loss: DDP must cope with unused parameters


distributed.setup()
out, batch = Path(sys.argv[1]), int(sys.argv[2])  # batch: per rank
torch.manual_seed(0)
x, y = torch.randn(44, 3), torch.randn(44, 1)
model = Net()
init = {k: v.tolist() for k, v in model.state_dict().items()}

reps = torch.tensor([i % 3 + 1 for i in range(44)])  # sample i holds i % 3 + 1 items, as a unit holds steps

def batch_loss(idx):  # two forwards in one loss, as the planner's options make
    rows = idx.repeat_interleave(reps[idx])
    (share,) = distributed.share_factors([len(rows)])  # the ranks hold different numbers of items
    fit_term = torch.nn.functional.mse_loss(model.body(x[rows]), y[rows])
    return share * fit_term + 0.1 * model.body(-x[idx]).square().mean()

epochs_done = []

def evaluate():  # falls every epoch, so the best epoch (select_min, which every rank must know) is the last
    epochs_done.append(1)
    return {"val_loss": -float(len(epochs_done))}

spec = FitSpec("toy", {}, {"n": 44}, epochs=2, batch_size=batch, lr=0.05, weight_decay=0.01, seed=0,
               final_name="toy.pt", grad_clip=1.0, optimizer="adamw", select_min="val_loss")
history = fit(model, 44, batch_loss, evaluate, out, spec, progress=False)
(out / f"rank{distributed.rank()}.json").write_text(json.dumps(
    {"init": init, "final": {k: v.tolist() for k, v in model.state_dict().items()},
     "losses": [e["train_loss"] for e in history["epochs"]]}))
distributed.teardown()  # a rank leaving with the group up may abort at exit
"""


@pytest.mark.slow
def test_two_gloo_ranks_train_what_one_process_does_with_the_same_global_batch(tmp_path):
    """DistributedDataParallel: 2 ranks x 3 samples a batch = 1 process x 6 (44 samples: the last
    global batch holds 2, one a rank), to float rounding, also where samples hold different numbers
    of items (weighed by ``share_factors``), and selecting the best epoch; the ranks' replicas are identical
    and the loss they log is one process's."""
    (tmp_path / "same.py").write_text(SAME_BATCH)
    one = subprocess.run([sys.executable, str(tmp_path / "same.py"), str(tmp_path / "one"), "6"], timeout=240,
                         capture_output=True, text=True)
    assert one.returncode == 0, one.stderr[-2000:]
    two = subprocess.run([sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2",
                          str(tmp_path / "same.py"), str(tmp_path / "two"), "3"], timeout=240, capture_output=True,
                         text=True)
    assert two.returncode == 0, two.stderr[-2000:]
    single = json.loads((tmp_path / "one" / "rank0.json").read_text())
    ranks = [json.loads((tmp_path / "two" / f"rank{r}.json").read_text()) for r in (0, 1)]
    assert ranks[0] == ranks[1]  # the replicas stay identical, and log the same loss ...
    assert np.allclose(ranks[0]["losses"], single["losses"], rtol=1e-5)  # ... the global batch's, not a sum
    final = ranks[0]["final"]
    assert final.keys() == single["final"].keys()
    for key, value in single["final"].items():
        assert np.allclose(final[key], value, rtol=1e-5, atol=1e-6), key
        if key.startswith("body."):  # it trained ...
            assert not np.allclose(value, single["init"][key], atol=1e-3), key
    assert final["spare.weight"] == single["final"]["spare.weight"] == single["init"]["spare.weight"]  # ... not this


NAN_ON_ONE_RANK = r"""
import json, sys
from pathlib import Path
import torch
from dgnav.train import distributed
from dgnav.train.loop import FitSpec, fit

distributed.setup()
out = Path(sys.argv[1])
torch.manual_seed(0)
x, y = torch.randn(24, 3), torch.randn(24, 1)
model = torch.nn.Linear(3, 1)
calls = []

def batch_loss(idx):  # rank 1's share of the first batch is non-finite
    calls.append(1)
    loss = torch.nn.functional.mse_loss(model(x[idx]), y[idx])
    return loss * float("nan") if distributed.rank() == 1 and len(calls) == 1 else loss

spec = FitSpec("toy", {}, {"n": 24}, epochs=2, batch_size=2, lr=0.05, weight_decay=0.0, seed=0, final_name="toy.pt")
history = fit(model, 24, batch_loss, lambda: {}, out, spec, progress=False)
(out / f"rank{distributed.rank()}.json").write_text(json.dumps({
    "bad": [e["bad_batches"] for e in history["epochs"]],
    "weights": [p.detach().tolist() for p in model.parameters()]}))
distributed.teardown()  # a rank leaving with the group up may abort at exit
"""


@pytest.mark.slow
def test_a_batch_non_finite_on_one_rank_is_skipped_by_every_rank(tmp_path):
    """All ranks must agree to step (``all_true``): a NaN loss on rank 1 alone skips the batch on
    both, so the replicas stay equal and finite."""
    (tmp_path / "nan.py").write_text(NAN_ON_ONE_RANK)
    run = subprocess.run([sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2",
                          str(tmp_path / "nan.py"), str(tmp_path / "nan")], timeout=240, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-2000:]
    ranks = _ranks(tmp_path / "nan")
    assert [r["bad"] for r in ranks] == [[1, 0], [1, 0]]
    assert ranks[0]["weights"] == ranks[1]["weights"]
    assert np.isfinite(np.concatenate([np.ravel(w) for w in ranks[0]["weights"]])).all()


def test_padded_repeats_the_first_samples_up_to_a_multiple_of_the_world():
    """An epoch's order padded so every rank gets a share (an empty share would hang DDP's all-reduce)."""
    from dgnav.train import distributed

    assert distributed.padded(np.arange(5), 2).tolist() == [0, 1, 2, 3, 4, 0]
    assert distributed.padded(np.arange(7), 3).tolist() == [0, 1, 2, 3, 4, 5, 6, 0, 1]
    assert distributed.padded(np.arange(6), 3).tolist() == list(range(6))
    order = np.array([4, 2, 0, 1, 3])
    assert distributed.padded(order, 1) is order
    shares = [distributed.share(distributed.padded(np.arange(5), 2), 2, r).tolist() for r in (0, 1)]
    assert shares == [[0, 2, 4], [1, 3, 0]]


def test_data_parallel_swaps_batchnorm_for_syncbatchnorm_under_nccl_only(monkeypatch):
    import torch

    from dgnav.model.view_encoder import ViewEncoder, ViewEncoderConfig
    from dgnav.train import distributed

    monkeypatch.setattr(distributed.dist, "is_initialized", lambda: True)
    monkeypatch.setattr(torch.nn.parallel, "DistributedDataParallel", lambda module, **kw: module)
    for backend, kind, other in (("nccl", torch.nn.SyncBatchNorm, torch.nn.BatchNorm2d),
                                 ("gloo", torch.nn.BatchNorm2d, torch.nn.SyncBatchNorm)):
        monkeypatch.setattr(distributed.dist, "get_backend", lambda b=backend: b)
        enc = ViewEncoder(ViewEncoderConfig(channels=(4, 8), feature_dim=6))
        wrapped = distributed.data_parallel(enc, lambda idx: idx)
        kinds = {type(m) for m in enc.modules()}
        assert wrapped.model is enc and kind in kinds and other not in kinds, backend


def test_under_torchrun_each_rank_needs_its_own_gpu(monkeypatch):
    import torch

    from dgnav.errors import ConfigError
    from dgnav.train import distributed

    monkeypatch.setenv("WORLD_SIZE", "2")
    monkeypatch.setenv("LOCAL_RANK", "1")
    with pytest.raises(ConfigError, match="local rank 1 was given cuda:0: each rank needs its own GPU"):
        distributed.setup(torch.device("cuda", 0))  # refused before any process group is joined


def test_on_gpus_the_view_encoders_batchnorm_becomes_syncbatchnorm_with_the_same_weights():
    """What NCCL's data_parallel does to the view encoder (SyncBatchNorm itself needs GPUs): its
    BatchNorm layers are swapped in place, the optimizer's parameters stay the model's, the
    checkpoint keys are unchanged, and without a process group it computes what BatchNorm does."""
    import copy

    import torch

    from dgnav.model.view_encoder import ViewEncoder, ViewEncoderConfig
    from dgnav.train import distributed

    torch.manual_seed(0)
    plain = ViewEncoder(ViewEncoderConfig(channels=(4, 8), feature_dim=6))
    synced = copy.deepcopy(plain)
    params = list(synced.parameters())
    assert distributed.sync_batch_norm(synced) is synced
    kinds = {type(m) for m in synced.modules()}
    assert torch.nn.SyncBatchNorm in kinds and torch.nn.BatchNorm2d not in kinds
    assert all(a is b for a, b in zip(synced.parameters(), params, strict=True))
    assert list(synced.state_dict()) == list(plain.state_dict())
    rgb, depth = torch.randint(0, 255, (5, 16, 16, 3), dtype=torch.uint8), 4 * torch.rand(5, 16, 16)
    for training in (True, False):  # batch statistics (which move the running ones), then the running ones
        assert torch.allclose(plain.train(training)(rgb, depth), synced.train(training)(rgb, depth), atol=1e-6)
    assert torch.equal(plain.cnn[1].running_var, synced.cnn[1].running_var)
    ViewEncoder(synced.config).load_state_dict(synced.state_dict())  # a plain encoder loads its checkpoint
    with pytest.raises(TypeError, match="got a BatchNorm layer itself"):
        distributed.sync_batch_norm(torch.nn.BatchNorm1d(3))


SHARDED_VALIDATION = r"""
import json, sys
from pathlib import Path
import numpy as np
import torch
from dgnav.model.policy import DGNavPlanner, PlannerConfig
from dgnav.model.view_encoder import N_CATEGORIES, N_COLORS, N_ROOMS, ViewEncoder, ViewEncoderConfig
from dgnav.train import distributed
from dgnav.train.step_metrics import evaluate_steps
from dgnav.train.step_samples import StepSamples
from dgnav.train.synthetic import SyntheticShape, synthetic_rollouts
from dgnav.train.view_encoder import evaluate_view_encoder

distributed.setup()
torch.set_num_threads(1)
torch.manual_seed(0)  # the same models on every rank
planner = DGNavPlanner(PlannerConfig(hidden=32, heads=4, graph_layers=1, text_layers=1, pano_layers=1, view_dim=8))
encoder = ViewEncoder(ViewEncoderConfig(channels=(4,), feature_dim=8)).eval()
rollouts, words = synthetic_rollouts(SyntheticShape(rollouts=9, steps=3, ghosts=4, words=6, view_dim=8), 1)
val = StepSamples(rollouts, words)  # 27 steps: 13 and 14 a rank
rng = np.random.default_rng(0)
views = {"rgb": rng.integers(0, 256, (13, 8, 8, 3), dtype=np.uint8), "depth": rng.uniform(0, 5, (13, 8, 8)),
         "room": rng.integers(0, N_ROOMS, 13), "categories": rng.random((13, N_CATEGORIES)) < 0.3,
         "colors": rng.random((13, N_COLORS)) < 0.3}
seen, batch = [], val.batch
val.batch = lambda idx: seen.extend(idx) or batch(idx)
steps = evaluate_steps(planner, val, batch_size=5)
out = Path(sys.argv[1])
out.mkdir(exist_ok=True)
(out / f"rank{distributed.rank()}.json").write_text(json.dumps(
    {"seen": seen, "steps": steps, "views": evaluate_view_encoder(encoder, views, batch_size=4)}))
distributed.teardown()
"""


@pytest.mark.slow
def test_two_gloo_ranks_split_the_validation_and_report_what_one_process_does(tmp_path):
    """Validation under torchrun: each rank runs the planner on its contiguous half of the steps
    (``shard_range``), and both report the metrics over all of them (``gathered``), those one
    process gives (the view encoder's average precisions too, which do not add up over shares)."""
    (tmp_path / "val.py").write_text(SHARDED_VALIDATION)
    one = subprocess.run([sys.executable, str(tmp_path / "val.py"), str(tmp_path / "one")], timeout=240,
                         capture_output=True, text=True)
    assert one.returncode == 0, one.stderr[-2000:]
    two = subprocess.run([sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2",
                          str(tmp_path / "val.py"), str(tmp_path / "two")], timeout=240, capture_output=True, text=True)
    assert two.returncode == 0, two.stderr[-2000:]
    single, ranks = json.loads((tmp_path / "one" / "rank0.json").read_text()), _ranks(tmp_path / "two")
    assert single["seen"] == list(range(27))
    assert ranks[0]["seen"] == list(range(13)) and ranks[1]["seen"] == list(range(13, 27))
    for r in ranks:
        assert r["steps"]["steps"] == 27 and r["steps"]["accuracy"] == single["steps"]["accuracy"]
        assert r["steps"]["stop_recall"] == single["steps"]["stop_recall"]
        assert np.isclose(r["steps"]["loss"], single["steps"]["loss"], rtol=1e-5)
        assert r["views"].keys() == single["views"].keys()
        for key, value in single["views"].items():
            assert np.isclose(r["views"][key], value, rtol=1e-5, equal_nan=True), key


@pytest.mark.slow
def test_the_dgnav_commands_train_every_model_under_torchrun(smoke_benchmark, tmp_path):
    """``torchrun -m dgnav.cli`` with 2 gloo ranks on the smoke benchmark: the waypoint predictor,
    the view encoder and a planner train, rank 0 alone reports (each summary printed once) and
    records the ranks, and DDP is told where no parameter can be unused (none of its warnings)."""
    import shutil
    from pathlib import Path

    root, _ = smoke_benchmark
    shutil.copytree(root, tmp_path / "runs" / "smoke" / "benchmark")
    config = Path(__file__).resolve().parents[2] / "configs" / "dgnav.yaml"
    outputs = []
    for command in (["train-waypoints", "--epochs", "1", "--poses", "4"], ["train-view-encoder", "--epochs", "1"],
                    ["train", "--config", str(config)]):
        done = subprocess.run([sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2",
                               "-m", "dgnav.cli", *command, "--profile", "smoke", "--device", "cpu",
                               "--workers", "1"], cwd=tmp_path, timeout=300, capture_output=True, text=True)
        assert done.returncode == 0, (command, done.stderr[-3000:])
        outputs.append((done.stdout, done.stderr))
    runs = tmp_path / "runs" / "smoke"
    assert (runs / "waypoints" / "predictor.pt").exists() and (runs / "view_encoder" / "view_encoder.pt").exists()
    assert (runs / "planners" / "dgnav" / "planner.pt").exists()
    assert "ranks: 2" in (runs / "planners" / "dgnav" / "config.yaml").read_text()
    written = ("waypoints/predictor.pt", "view_encoder/view_encoder.pt", "planners/dgnav/planner.pt")
    for (out, _), path in zip(outputs, written):
        assert sum(f"-> runs/smoke/{path}" in row for row in out.splitlines()) == 1, out
    assert all("find_unused_parameters=True was specified" not in err for _, err in outputs[:2])  # DDP: on stderr
