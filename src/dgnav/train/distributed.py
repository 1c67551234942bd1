"""Data-parallel training under ``torchrun`` (gloo on CPU, nccl on GPU).

``setup()`` joins the process group that ``torchrun`` describes through RANK / WORLD_SIZE /
MASTER_ADDR (a no-op for a plain single process). Training loops split each global batch
deterministically by rank (:func:`rank_slice`), average gradients across ranks
(:func:`average_gradients`, as DDP does) and write checkpoints and logs from rank 0 only.

    torchrun --nproc_per_node 2 -m dgnav.cli train-planner --profile quick --distributed
"""

from __future__ import annotations

import os

import torch
import torch.distributed as dist


def setup() -> bool:
    """Join the torchrun process group if there is one; True when distributed."""
    if dist.is_initialized():
        return True
    if int(os.environ.get("WORLD_SIZE", "1")) <= 1:
        return False
    dist.init_process_group("nccl" if torch.cuda.is_available() else "gloo")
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


def average_gradients(parameters) -> None:
    """All-reduce and average gradients across ranks (what DDP does, callable from any loop)."""
    if not dist.is_initialized():
        return
    n = world_size()
    for p in parameters:
        if p.grad is None:
            p.grad = torch.zeros_like(p)
        dist.all_reduce(p.grad)
        p.grad /= n


def all_true(flag: bool) -> bool:
    """True on every rank only if ``flag`` is True on every rank."""
    if not dist.is_initialized():
        return flag
    t = torch.tensor([1 if flag else 0])
    dist.all_reduce(t, op=dist.ReduceOp.MIN)
    return bool(t.item())
