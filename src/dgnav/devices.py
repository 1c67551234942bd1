"""Where the models run: one device setting, threaded through training and evaluation.

A device setting is ``auto`` (CUDA when torch sees a GPU, else the CPU), ``cpu``, ``cuda`` or
``cuda:N``. :func:`check_device` validates its spelling (a config may name a GPU on a machine
that has none, e.g. to be read there); :func:`resolve_device` turns it into a
:class:`torch.device`, failing with a :class:`~dgnav.errors.ConfigError` that names the field when
the GPU asked for is not there. Under ``torchrun`` a plain ``cuda`` (or ``auto`` on a GPU node)
means this rank's ``cuda:$LOCAL_RANK``. Resolving a CUDA device sets ``CUBLAS_WORKSPACE_CONFIG``
(unless set) so that cuBLAS, started later, is deterministic as training asks.

The precision is ``fp32`` or ``bf16`` (:func:`check_precision`): bf16 runs the forward passes
under :func:`torch.autocast` with bfloat16, on CUDA only (:func:`autocast`); fp32 changes nothing.

Models are built on the CPU (their initialisation draws from the CPU generator, so a seed gives
the same initial weights on every device) and then moved; batches are collated on the CPU and
moved (:func:`to_device`). :class:`OnDevice` lets code written for CPU tensors (the agent's
policies: CPU inputs in, ``.numpy()`` on the outputs) drive a model on any device.
Nothing here is global: every caller passes its device on.
"""

from __future__ import annotations

import dataclasses
import os
import re
from contextlib import nullcontext

import torch

from dgnav.device_settings import DEVICE_HELP, DEVICE_PATTERN, PRECISIONS
from dgnav.errors import ConfigError

_SPELLING = re.compile(DEVICE_PATTERN)
CUBLAS_WORKSPACE = ":4096:8"  # CUBLAS_WORKSPACE_CONFIG for deterministic cuBLAS (PyTorch's reproducibility notes)


def check_device(spec, field: str = "device") -> str:
    """``spec`` as a device setting string (a :class:`torch.device` is spelled out); a
    :class:`ConfigError` naming ``field`` if it is not one."""
    if isinstance(spec, torch.device):
        spec = str(spec)
    if not isinstance(spec, str) or not _SPELLING.match(spec):
        raise ConfigError(f"{field} must be {DEVICE_HELP}, got {spec!r}")
    return spec


def resolve_device(spec="auto", field: str = "device") -> torch.device:
    """The :class:`torch.device` of a device setting (module doc); ``None`` means ``auto``."""
    spec = check_device("auto" if spec is None else spec, field)
    if spec == "cpu" or (spec == "auto" and not torch.cuda.is_available()):
        return torch.device("cpu")
    if not torch.cuda.is_available():
        raise ConfigError(f"{field} {spec!r}: torch sees no CUDA device on this machine (torch {torch.__version__}"
                          f"{', a CPU-only build' if torch.version.cuda is None else ''}); use cpu or auto")
    if spec in ("auto", "cuda"):
        # torchrun: one GPU per rank; current_device() only without it (it would start CUDA here)
        local_rank = os.environ.get("LOCAL_RANK")
        index = int(local_rank) if local_rank is not None else torch.cuda.current_device()
    else:
        index = int(spec.split(":")[1])
    if index >= torch.cuda.device_count():
        raise ConfigError(f"{field} {spec!r}: cuda:{index} asked for, but this machine has "
                          f"{torch.cuda.device_count()} CUDA device(s)")
    # deterministic cuBLAS, which training's deterministic kernels need; read when cuBLAS starts, so
    # set here, before any model reaches the GPU (a value the caller set is kept). Where cuBLAS already
    # ran in this process (GPU work before dgnav's), setting it now only silences PyTorch's warning.
    os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", CUBLAS_WORKSPACE)
    return torch.device("cuda", index)


def check_precision(precision: str, device: torch.device | None = None, field: str = "precision") -> str:
    """``precision`` if it is one of :data:`PRECISIONS` (and bf16 only with a CUDA ``device``, when given)."""
    if precision not in PRECISIONS:
        raise ConfigError(f"{field} must be one of {PRECISIONS}, got {precision!r}")
    if precision == "bf16" and device is not None and torch.device(device).type != "cuda":
        raise ConfigError(f"{field} 'bf16' autocasts on CUDA only; the device is {device}")
    return precision


def autocast(device: torch.device, precision: str = "fp32"):
    """The context the forward passes run in: bf16 autocast on CUDA, else nothing at all."""
    if check_precision(precision, device) == "fp32":
        return nullcontext()
    return torch.autocast(device_type="cuda", dtype=torch.bfloat16)


def module_device(module: torch.nn.Module) -> torch.device:
    """The device of a module's first parameter or buffer (the CPU for a module with neither)."""
    for t in module.parameters():
        return t.device
    for t in module.buffers():
        return t.device
    return torch.device("cpu")


def to_device(obj, device: torch.device):
    """``obj`` with every tensor in it on ``device``: tensors, and dicts, lists, tuples and
    dataclasses (e.g. :class:`~dgnav.model.planner_inputs.PlannerInputs`) of them; anything else as
    it is. A tensor already there is returned as it is (no copy)."""
    if isinstance(obj, torch.Tensor):
        return obj.to(device)
    if isinstance(obj, dict):
        return {k: to_device(v, device) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return type(obj)(to_device(v, device) for v in obj)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return dataclasses.replace(obj, **{f.name: to_device(getattr(obj, f.name), device)
                                           for f in dataclasses.fields(obj) if f.init})
    return obj


class OnDevice:
    """A model on its device, called with CPU inputs: they are moved there, the forward runs (under
    :func:`autocast` with ``precision``), and the outputs come back to the CPU as float32 or their
    own integer / bool type. Everything else (``config``, ``eval()``, methods, attributes) is the
    model's; ``eval()`` and ``train()`` return the wrapper. On the CPU in fp32 the calls are the
    model's own calls, the same numbers."""

    def __init__(self, model: torch.nn.Module, precision: str = "fp32"):
        self.model = model
        self.device = module_device(model)
        self.precision = check_precision(precision, self.device)

    def __call__(self, *args, **kwargs):
        args = [self._moved(a) for a in args]
        kwargs = {k: self._moved(v) for k, v in kwargs.items()}
        with autocast(self.device, self.precision):
            out = self.model(*args, **kwargs)
        return _to_cpu(out)

    def _moved(self, arg):
        """A tensor or dataclass argument on the device; others (flags, the planner's per-episode
        ``cache`` dict, which the model fills itself) as they are, so the model sees the caller's object."""
        is_data = dataclasses.is_dataclass(arg) and not isinstance(arg, type)
        return to_device(arg, self.device) if isinstance(arg, torch.Tensor) or is_data else arg

    def eval(self) -> OnDevice:
        self.model.eval()
        return self

    def train(self, mode: bool = True) -> OnDevice:
        self.model.train(mode)
        return self

    def __getattr__(self, name):  # only called for what the wrapper itself lacks
        if "model" not in self.__dict__:
            raise AttributeError(name)
        return getattr(self.__dict__["model"], name)


def _to_cpu(obj):
    if isinstance(obj, torch.Tensor):
        obj = obj.cpu()
        return obj.float() if obj.is_floating_point() and obj.dtype != torch.float32 else obj
    if isinstance(obj, dict):
        return {k: _to_cpu(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return type(obj)(_to_cpu(v) for v in obj)
    return obj
