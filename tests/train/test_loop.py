"""The epoch loop's learning-rate schedules (per-epoch cosine, per-update warm-up + cosine) and its
deterministic kernels."""

import json
import math

import pytest
import torch

from dgnav.errors import ConfigError, DgnavError
from dgnav.train import loop
from dgnav.train.loop import FitSpec, deterministic_algorithms, deterministic_training, fit, update_lr_factor
from dgnav.train.stage_a_training import PlannerTrainConfig
from dgnav.train.stage_b import dagger


def test_update_factor_warms_up_linearly_then_decays_to_zero():
    # 10 updates, 4 of warm-up: 1/4 .. 4/4, then a cosine over the 6 that remain
    assert [update_lr_factor(u, 10, 4) for u in range(4)] == [0.25, 0.5, 0.75, 1.0]
    assert update_lr_factor(4, 10, 4) == 1.0
    assert update_lr_factor(7, 10, 4) == pytest.approx(0.5)
    assert update_lr_factor(10, 10, 4) == pytest.approx(0.0)
    assert update_lr_factor(0, 10, 0) == 1.0  # no warm-up: the cosine from the first update


def _toy_fit(out, schedule, warmup=0, stop_at_epoch=None):
    """A linear model on 12 samples, 3 a batch (4 updates an epoch), 3 epochs; returns the
    learning rate each batch saw, the history and the weights."""
    torch.manual_seed(0)
    x, y = torch.randn(12, 3), torch.randn(12, 1)
    model = torch.nn.Linear(3, 1)
    groups = [{"params": list(model.parameters())}]  # the optimizer keeps this dict (until a resume)
    lrs = []

    def batch_loss(idx):
        assert torch.are_deterministic_algorithms_enabled()
        lrs.append(groups[0]["lr"])
        return torch.nn.functional.mse_loss(model(x[idx]), y[idx])

    def on_epoch_start(epoch):
        if epoch == stop_at_epoch:
            raise KeyboardInterrupt  # the run dies here; last.pt of the epoch before is left

    spec = FitSpec("toy", {}, {"n": 12}, epochs=3, batch_size=3, lr=0.1, weight_decay=0.0, seed=0,
                   final_name="toy.pt", schedule=schedule, warmup_updates=warmup)
    history = fit(model, 12, batch_loss, lambda: {}, out, spec, progress=False, param_groups=groups,
                  on_epoch_start=on_epoch_start)
    return lrs, history, model.state_dict()


def test_epoch_schedule_keeps_one_rate_per_epoch(tmp_path):
    lrs, _, _ = _toy_fit(tmp_path, "epoch")
    expected = [0.1 * (1 + math.cos(math.pi * e / 3)) / 2 for e in range(3)]
    assert lrs == pytest.approx([r for r in expected for _ in range(4)])


def test_update_schedule_steps_every_batch_and_resumes_where_it_stopped(tmp_path):
    lrs, whole, weights = _toy_fit(tmp_path / "whole", "update", warmup=2)
    assert lrs == pytest.approx([0.1 * update_lr_factor(u, 12, 2) for u in range(12)])
    with pytest.raises(KeyboardInterrupt):
        _toy_fit(tmp_path / "killed", "update", warmup=2, stop_at_epoch=2)
    _, resumed, resumed_weights = _toy_fit(tmp_path / "killed", "update", warmup=2)
    # (the resumed optimizer holds new group dicts, so the rates are checked through the weights)
    assert [e["train_loss"] for e in resumed["epochs"]] == [e["train_loss"] for e in whole["epochs"]]
    assert all(torch.equal(weights[k], resumed_weights[k]) for k in weights)


def test_schedule_options_are_checked_and_left_out_of_saved_configs_at_their_defaults():
    with pytest.raises(ConfigError, match="schedule"):
        PlannerTrainConfig(lr_schedule="linear")
    with pytest.raises(ConfigError, match="warmup_updates"):
        PlannerTrainConfig(warmup_updates=10)  # a warm-up needs the per-update schedule
    with pytest.raises(ConfigError, match="warmup_updates"):
        FitSpec("toy", {}, {}, 1, 1, 0.1, 0.0, 0, "toy.pt", schedule="update", warmup_updates=-1)
    assert "lr_schedule" not in PlannerTrainConfig().to_dict()
    saved = PlannerTrainConfig(lr_schedule="update", warmup_updates=100).to_dict()
    assert (saved["lr_schedule"], saved["warmup_updates"]) == ("update", 100)


def test_fit_trains_with_deterministic_kernels_and_restores_the_setting(tmp_path):
    # _toy_fit's batch_loss asserts they are on; the caller's setting is back afterwards
    assert not torch.are_deterministic_algorithms_enabled()
    _toy_fit(tmp_path, "epoch")
    assert not torch.are_deterministic_algorithms_enabled()
    torch.use_deterministic_algorithms(True)
    try:
        with deterministic_algorithms():
            assert torch.is_deterministic_algorithms_warn_only_enabled()
        assert torch.are_deterministic_algorithms_enabled()
        assert not torch.is_deterministic_algorithms_warn_only_enabled()
    finally:
        torch.use_deterministic_algorithms(False)


def test_training_on_a_gpu_holds_attention_to_its_math_kernel(monkeypatch):
    """The flash / memory-efficient / cuDNN attention backwards stay nondeterministic under warn-only:
    training a GPU model allows only the math kernel; a CPU model's kernels never change (the
    setting is global, so it is not taken for a CPU model even where a GPU is busy)."""
    kernels = (torch.backends.cuda.flash_sdp_enabled, torch.backends.cuda.mem_efficient_sdp_enabled,
               torch.backends.cuda.cudnn_sdp_enabled, torch.backends.cuda.math_sdp_enabled)
    every, math_only = [True] * 4, [False, False, False, True]
    assert [k() for k in kernels] == every
    for device in (None, torch.device("cpu")):
        with deterministic_algorithms(device):
            assert [k() for k in kernels] == every
    with deterministic_algorithms(torch.device("cuda", 0)):
        assert [k() for k in kernels] == math_only
    assert [k() for k in kernels] == every

    seen = []

    @deterministic_training
    def train(model):
        seen.append([k() for k in kernels])

    train(torch.nn.Linear(2, 2))
    monkeypatch.setattr(loop, "module_device", lambda model: torch.device("cuda", 0))  # as for a GPU model
    train(torch.nn.Linear(2, 2))
    assert seen == [every, math_only]
    assert fit.__wrapped__ and dagger.__wrapped__  # both train under it


def _toy_spec(**kw):
    return FitSpec("toy", {}, {"n": 12}, epochs=3, batch_size=3, lr=0.1, weight_decay=0.0, seed=0,
                   final_name="toy.pt", **kw)


def _toy_problem():
    """A linear model on 12 samples and its batch loss."""
    torch.manual_seed(0)
    x, y = torch.randn(12, 3), torch.randn(12, 1)
    model = torch.nn.Linear(3, 1)
    return model, lambda idx: torch.nn.functional.mse_loss(model(x[idx]), y[idx])


def _logged_steps(folder):
    return [json.loads(line)["step"] for line in (folder / "metrics.jsonl").read_text().splitlines()]


def test_a_kill_between_the_checkpoint_and_the_logs_is_caught_up_on_resume(tmp_path, monkeypatch):
    model, loss = _toy_problem()
    real = loop.write_json

    def dies_at_the_last_history(path, obj):
        if path.name == "history.json" and len(obj["epochs"]) == 3:
            raise KeyboardInterrupt  # last.pt of epoch 3 is written, history.json and the logs are not
        real(path, obj)

    monkeypatch.setattr(loop, "write_json", dies_at_the_last_history)
    with pytest.raises(KeyboardInterrupt):
        fit(model, 12, loss, lambda: {}, tmp_path, _toy_spec(), progress=False)
    monkeypatch.setattr(loop, "write_json", real)
    assert len(json.loads((tmp_path / "history.json").read_text())["epochs"]) == 2 and _logged_steps(tmp_path) == [1, 2]
    fit(model, 12, loss, lambda: {}, tmp_path, _toy_spec(), progress=False)
    assert [r["epoch"] for r in json.loads((tmp_path / "history.json").read_text())["epochs"]] == [1, 2, 3]
    assert _logged_steps(tmp_path) == [1, 2, 3]
    fit(model, 12, loss, lambda: {}, tmp_path, _toy_spec(), progress=False)  # finished: nothing logged twice
    assert _logged_steps(tmp_path) == [1, 2, 3]


def test_selection_with_no_finite_validation_value_is_a_clear_error(tmp_path):
    model, loss = _toy_problem()
    with pytest.raises(DgnavError, match="no epoch had a finite val_loss"):
        fit(model, 12, loss, lambda: {"val_loss": float("nan")}, tmp_path, _toy_spec(select_min="val_loss"),
            progress=False)
    values = iter([float("nan"), 2.0, float("nan")])  # a non-finite epoch is never the best
    fit(model, 12, loss, lambda: {"val_loss": next(values)}, tmp_path / "b", _toy_spec(select_min="val_loss"),
        progress=False)
    assert json.loads((tmp_path / "b" / "history.json").read_text())["best"]["epoch"] == 2


def test_select_min_keeps_the_lowest_epoch_in_the_final_file_and_the_model(tmp_path):
    """``select_min``: the final file and the returned model are the lowest epoch's (the earliest of
    a tie), not the last one's, and the history says which epoch and value that was."""
    from dgnav.checkpoint import load_checkpoint

    torch.manual_seed(0)
    x, y = torch.randn(12, 3), torch.randn(12, 1)
    model = torch.nn.Linear(3, 1)
    values = iter([3.0, 1.0, 1.0, 2.0])  # epoch 2 is the lowest, epoch 3 only ties it

    def loss(idx):
        return torch.nn.functional.mse_loss(model(x[idx]), y[idx])

    spec = FitSpec("toy", {}, {"n": 12}, epochs=4, batch_size=3, lr=0.1, weight_decay=0.0, seed=0,
                   final_name="toy.pt", select_min="val_loss")
    history = fit(model, 12, loss, lambda: {"val_loss": next(values)}, tmp_path, spec, progress=False)
    assert history["best"] == {"epoch": 2, "key": "val_loss", "value": 1.0}
    assert json.loads((tmp_path / "history.json").read_text())["best"]["epoch"] == 2
    final, best, last = (load_checkpoint(tmp_path / f) for f in ("toy.pt", "best.pt", "last.pt"))
    assert final["step"] == best["step"] == 2 and last["step"] == 4
    for k, v in model.state_dict().items():
        assert torch.equal(v, final["model"][k]) and torch.equal(v, best["model"][k])
    assert not all(torch.equal(model.state_dict()[k], last["model"][k]) for k in last["model"])
