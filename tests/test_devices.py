"""The device setting (dgnav.devices): spellings, resolution with and without CUDA, precision,
moving batches, the OnDevice wrapper, and the errors the run config and the commands give."""

import os
from dataclasses import dataclass

import pytest
import torch

from dgnav.cli import main
from dgnav.config import RunConfig, load_run_config
from dgnav.devices import OnDevice, check_device, check_precision, module_device, resolve_device, to_device
from dgnav.errors import ConfigError


@pytest.fixture
def no_cuda(monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)


@pytest.fixture
def two_gpus(monkeypatch):
    """torch believes it has two GPUs (resolution only: nothing is put on them)."""
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    monkeypatch.setattr(torch.cuda, "device_count", lambda: 2)
    monkeypatch.setattr(torch.cuda, "current_device", lambda: 0)
    monkeypatch.delenv("LOCAL_RANK", raising=False)
    monkeypatch.setenv("CUBLAS_WORKSPACE_CONFIG", "")  # recorded, so that the teardown removes what is set
    monkeypatch.delenv("CUBLAS_WORKSPACE_CONFIG")


@pytest.mark.parametrize("spec", ["auto", "cpu", "cuda", "cuda:0", "cuda:12"])
def test_device_spellings(spec):
    assert check_device(spec) == spec
    assert check_device(torch.device("cpu")) == "cpu"


@pytest.mark.parametrize("spec", ["gpu", "cuda:", "cuda:x", "CPU", "", 0, None])
def test_other_spellings_fail_naming_the_field(spec):
    with pytest.raises(ConfigError, match="RunConfig.device must be auto"):
        check_device(spec, "RunConfig.device")


def test_without_cuda_auto_is_the_cpu_and_cuda_fails_naming_the_field(no_cuda):
    assert resolve_device("auto") == resolve_device(None) == resolve_device("cpu") == torch.device("cpu")
    for spec in ("cuda", "cuda:1"):
        with pytest.raises(ConfigError, match=rf"--device '{spec}': torch sees no CUDA device"):
            resolve_device(spec, "--device")


def test_with_cuda_auto_takes_it_and_torchrun_ranks_take_their_own(two_gpus, monkeypatch):
    assert resolve_device("auto") == resolve_device("cuda") == torch.device("cuda", 0)
    assert resolve_device("cuda:1") == torch.device("cuda", 1)
    assert resolve_device("cpu") == torch.device("cpu")
    with pytest.raises(ConfigError, match="cuda:2 asked for, but this machine has 2 CUDA device"):
        resolve_device("cuda:2")
    monkeypatch.setenv("LOCAL_RANK", "1")
    monkeypatch.setattr(torch.cuda, "current_device", lambda: pytest.fail("asked, which starts CUDA on GPU 0"))
    assert resolve_device("auto") == resolve_device("cuda") == torch.device("cuda", 1)
    assert resolve_device("cuda:0") == torch.device("cuda", 0)  # an explicit index wins


def test_a_cuda_device_makes_cublas_deterministic_before_it_starts(two_gpus, monkeypatch):
    resolve_device("cpu")
    assert "CUBLAS_WORKSPACE_CONFIG" not in os.environ  # the CPU leaves the environment alone
    resolve_device("cuda")
    assert os.environ["CUBLAS_WORKSPACE_CONFIG"] == ":4096:8"
    monkeypatch.setenv("CUBLAS_WORKSPACE_CONFIG", ":16:8")  # the caller's own setting is kept
    resolve_device("cuda:1")
    assert os.environ["CUBLAS_WORKSPACE_CONFIG"] == ":16:8"


def test_precision_is_fp32_or_bf16_on_cuda():
    assert check_precision("fp32", torch.device("cpu")) == "fp32"
    assert check_precision("bf16", torch.device("cuda", 0)) == "bf16"
    assert check_precision("bf16") == "bf16"  # no device yet: the spelling only
    with pytest.raises(ConfigError, match="autocasts on CUDA only"):
        check_precision("bf16", torch.device("cpu"))
    with pytest.raises(ConfigError, match=r"--precision must be one of \('fp32', 'bf16'\)"):
        check_precision("fp16", field="--precision")


@dataclass
class Batch:
    x: torch.Tensor
    rows: list
    note: str
    missing: torch.Tensor | None = None


def test_to_device_moves_tensors_inside_containers_and_dataclasses():
    x = torch.arange(3)
    batch = to_device(Batch(x, [x, {"y": x}], "n"), torch.device("cpu"))
    assert batch.x is x and batch.rows[0] is x and batch.rows[1]["y"] is x  # on its device already: no copy
    assert batch.note == "n" and batch.missing is None
    assert module_device(torch.nn.Linear(2, 2)) == module_device(torch.nn.Module()) == torch.device("cpu")


class Cached(torch.nn.Module):
    """Fills the caller's cache dict and returns a bf16 tensor, as a planner in autocast would."""

    def __init__(self):
        super().__init__()
        self.lin = torch.nn.Linear(2, 2)

    def forward(self, batch: Batch, cache: dict | None = None):
        if cache is not None:
            cache["seen"] = cache.get("seen", 0) + 1
        return {"logits": self.lin(batch.x).to(torch.bfloat16), "ids": [batch.x.long()]}


def test_on_device_calls_the_model_with_the_callers_cache_and_gives_cpu_float32():
    model = Cached()
    wrapped = OnDevice(model)
    assert wrapped.eval() is wrapped and not model.training and wrapped.lin is model.lin
    cache = {}
    x = torch.ones(1, 2)
    out = wrapped(Batch(x, [], ""), cache=cache)
    wrapped(Batch(x, [], ""), cache=cache)
    assert cache == {"seen": 2}  # the model saw the caller's dict, not a copy
    assert out["logits"].dtype == torch.float32 and out["ids"][0].dtype == torch.long
    assert torch.equal(out["logits"], model(Batch(x, [], ""))["logits"].float())
    with pytest.raises(ConfigError, match="autocasts on CUDA only"):
        OnDevice(model, precision="bf16")


def test_the_run_config_checks_its_device_and_the_run_its_gpu(tmp_path, no_cuda):
    assert RunConfig("x").device == "auto" and RunConfig("x").precision == "fp32"
    with pytest.raises(ConfigError, match="RunConfig.device must be"):
        RunConfig("x", device="gpu")
    with pytest.raises(ConfigError, match="RunConfig.precision 'bf16' autocasts on CUDA only"):
        RunConfig("x", device="cpu", precision="bf16")
    path = tmp_path / "gpu.yaml"
    path.write_text("name: gpu\ndevice: cuda\nprecision: bf16\n")
    run = load_run_config(path)  # a config for a GPU node reads anywhere
    assert (run.device, run.precision) == ("cuda", "bf16")
    from dgnav.stages import train_run

    with pytest.raises(ConfigError, match="RunConfig.device 'cuda': torch sees no CUDA device"):
        train_run("smoke", path)  # ... and fails before any work where there is no GPU
    with pytest.raises(ConfigError, match="--precision 'bf16' autocasts on CUDA only"):
        train_run("smoke", path, device="cpu", precision="bf16")


@pytest.mark.parametrize("command", [["train", "--config", "configs/dgnav.yaml"], ["eval"], ["train-waypoints"],
                                     ["train-view-encoder"]])
def test_the_commands_name_the_device_option(command, capsys, no_cuda):
    assert main([*command, "--profile", "smoke", "--device", "cuda:0"]) == 1
    assert "--device 'cuda:0': torch sees no CUDA device" in capsys.readouterr().err


@pytest.mark.parametrize("stage", ["agreement_run", "node_gate_means", "trace_episode"])
def test_the_analysis_stages_take_a_device_and_resolve_it_before_reading_a_file(stage, no_cuda):
    import dgnav.stages

    args = {"node_gate_means": ("no-such-profile", ["gating"])}.get(stage, ("no-such-profile",))
    # the device is resolved before any file is read: without a GPU, the missing profile is never reached
    with pytest.raises(ConfigError, match="device 'cuda:0': torch sees no CUDA device"):
        getattr(dgnav.stages, stage)(*args, device="cuda:0")
