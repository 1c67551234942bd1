"""Data-parallel training under ``torchrun`` (gloo on CPU, nccl on GPU).

``setup()`` joins the process group that ``torchrun`` describes through RANK / WORLD_SIZE /
MASTER_ADDR (a no-op for a plain single process). Training loops split each global batch
deterministically by rank (:func:`rank_slice`), average gradients across ranks
(:func:`average_gradients`, as DDP does) and write checkpoints and logs from rank 0 only.

    torchrun --standalone --nproc_per_node 2 -m dgnav.cli train --config configs/dgnav.yaml
"""

from __future__ import annotations

import os
from datetime import timedelta

import torch
import torch.distributed as dist


def setup() -> bool:
    """Join the torchrun process group if there is one; True when distributed."""
    if dist.is_initialized():
        return True
    if int(os.environ.get("WORLD_SIZE", "1")) <= 1:
        return False
    # a long timeout: rank 0 may collect Stage A rollouts for a long while before the first barrier
    dist.init_process_group("nccl" if torch.cuda.is_available() else "gloo", timeout=timedelta(hours=12))
    return True


def rank() -> int:
    return dist.get_rank() if dist.is_initialized() else 0


def world_size() -> int:
    return dist.get_world_size() if dist.is_initialized() else 1


def is_main() -> bool:
    return rank() == 0


def barrier() -> None:
    if dist.is_initialized():
        dist.barrier()


def rank_slice(indices, per_rank: int):
    """This rank's share of a global batch of ``per_rank * world_size`` indices."""
    r = rank()
    return indices[r * per_rank:(r + 1) * per_rank]


def average_gradients(parameters, weight: float = 1.0) -> None:
    """All-reduce gradients across ranks as a ``weight``-weighted mean (weight = the rank's
    samples in the batch, so a rank with an empty last slice does not dilute the step)."""
    if not dist.is_initialized():
        return
    total = torch.tensor([float(weight)])
    dist.all_reduce(total)
    for p in parameters:
        if p.grad is None:
            p.grad = torch.zeros_like(p)
        p.grad *= weight
        dist.all_reduce(p.grad)
        p.grad /= total.clamp(min=1e-12)


def gather_objects(obj) -> list:
    """Every rank's ``obj`` (picklable), in rank order, on every rank; ``[obj]`` outside torchrun."""
    if not dist.is_initialized():
        return [obj]
    out = [None] * dist.get_world_size()
    dist.all_gather_object(out, obj)
    return out


def all_true(flag: bool) -> bool:
    """True on every rank only if ``flag`` is True on every rank."""
    if not dist.is_initialized():
        return flag
    t = torch.tensor([1 if flag else 0])
    dist.all_reduce(t, op=dist.ReduceOp.MIN)
    return bool(t.item())
