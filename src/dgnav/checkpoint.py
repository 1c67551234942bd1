"""Self-describing checkpoints, written atomically (docs/design.md 4).

A checkpoint is a dict with at least ``kind``, ``model`` (state dict), ``model_config``,
``optimizer``, ``step`` and ``rng`` (torch, numpy, python states); it is saved to a temp
file in the same folder, fsynced and moved into place, so a killed run never leaves a
half-written checkpoint.
"""

from __future__ import annotations

import dataclasses
import io
import random
from pathlib import Path

import numpy as np
import torch

from dgnav.errors import ConfigError, DgnavError
from dgnav.io import atomic_write_bytes


def rng_state(np_rng: np.random.Generator | None = None) -> dict:
    """The torch (CPU, and CUDA once CUDA is in use), python and numpy generator states."""
    state = {"torch": torch.get_rng_state(), "python": random.getstate(),
             "numpy": None if np_rng is None else np_rng.bit_generator.state}
    if torch.cuda.is_available() and torch.cuda.is_initialized():  # dropout on a GPU draws from its generator
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def restore_rng(state: dict, np_rng: np.random.Generator | None = None) -> None:
    torch.set_rng_state(state["torch"])
    random.setstate(state["python"])
    if np_rng is not None and state.get("numpy") is not None:
        np_rng.bit_generator.state = state["numpy"]
    if state.get("cuda") is not None and torch.cuda.is_available():  # as many GPUs as both machines have
        for index, cuda_state in enumerate(state["cuda"][:torch.cuda.device_count()]):
            torch.cuda.set_rng_state(cuda_state, index)


def save_checkpoint(path: str | Path, checkpoint: dict) -> None:
    missing = {"kind", "model", "model_config", "step"} - set(checkpoint)
    if missing:
        raise DgnavError(f"save_checkpoint: missing keys {sorted(missing)}")
    buf = io.BytesIO()
    torch.save(checkpoint, buf)
    atomic_write_bytes(path, buf.getvalue())


def load_checkpoint(path: str | Path, kind: str | None = None, map_location="cpu") -> dict:
    """A checkpoint's dict, its tensors on ``map_location`` (a device; the CPU by default, so a
    checkpoint written on a GPU loads anywhere)."""
    path = Path(path)
    if not path.exists():
        raise DgnavError(f"{path}: no checkpoint")
    try:
        ckpt = torch.load(io.BytesIO(path.read_bytes()), map_location=map_location, weights_only=False)
    except Exception as exc:  # torch raises several types for a corrupt file
        raise DgnavError(f"{path}: unreadable checkpoint ({exc})") from exc
    if kind is not None and ckpt.get("kind") != kind:
        raise DgnavError(f"{path}: a {ckpt.get('kind')!r} checkpoint, expected {kind!r}")
    return ckpt


def model_config(checkpoint: dict, config_cls, path: str | Path) -> dict:
    """``checkpoint["model_config"]``, checked against ``config_cls`` (the model's config dataclass):
    a field this code does not know (a checkpoint written by newer code, or by an option since
    removed) is a :class:`~dgnav.errors.ConfigError` naming the file and the fields."""
    config = checkpoint["model_config"]
    unknown = sorted(set(config) - {f.name for f in dataclasses.fields(config_cls)})
    if unknown:
        raise ConfigError(f"{path}: its model config has field(s) {unknown} that {config_cls.__name__} does "
                          f"not have here (written by another version of dgnav?)")
    return config
