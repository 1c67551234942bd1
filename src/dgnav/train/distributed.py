"""Data-parallel training under ``torchrun``: torch's DistributedDataParallel, NCCL on GPUs, gloo on CPUs.

``setup(device)`` joins the process group that ``torchrun`` describes through RANK / WORLD_SIZE /
MASTER_ADDR, with the NCCL backend when the device is CUDA (one GPU per rank, ``cuda:$LOCAL_RANK``)
and gloo otherwise; it is a no-op for a plain single process. The training loop
(:func:`dgnav.train.loop.fit`) then

* splits each epoch as :class:`torch.utils.data.DistributedSampler` does: the shuffled order (the
  same on every rank) is padded to a multiple of the world size with its first samples
  (:func:`padded`), each global batch of ``batch_size * world`` samples is dealt out to the ranks
  (:func:`share`: rank r takes every world-th sample from the r-th), so every rank has the same
  number of samples in every batch and the global batch is the one a single process would take;
* wraps its loss function with :func:`data_parallel`: a
  :class:`~torch.nn.parallel.DistributedDataParallel` over a module that holds the model and whose
  forward is the loss, so every forward inside the loss (the planner runs up to three) is seen by
  DDP, and the backward averages the gradients across ranks (with ``find_unused_parameters`` where
  an option's head may take no part in a loss: ``FitSpec.unused_parameters``);
* writes checkpoints, logs and TensorBoard scalars from rank 0 only.

Validation is split too: an evaluator runs its model on this rank's contiguous share of the items
(:func:`shard_range`) and :func:`gathered` hands every rank all ranks' outputs in item order, so
each rank computes the same metrics from the whole split, as one process does, for 1 / world of
the model's work (``tests/train``).

With equal shares DDP's mean over ranks is the mean over the global batch, so two ranks with
``batch_size`` b train what one process with 2b does, up to float rounding (``tests/train``); on
GPUs BatchNorm layers become SyncBatchNorm for this (:func:`sync_batch_norm`), on gloo they keep
per-rank batch statistics. Where
a sample holds a varying number of items (a Stage A unit: a rollout of 1-15 steps, a pack of
relabelled steps), each rank scales its mean by :func:`share_factors`, so that the average over the
ranks is still the mean over the global batch's steps. The logged training loss is the mean of the
global batches' losses (:func:`mean_over_ranks`). A
run whose sample count is not a multiple of the world size repeats that few samples an epoch.

    torchrun --standalone --nproc_per_node 2 -m dgnav.cli train --config configs/dgnav.yaml
    torchrun --nnodes 2 --node_rank 0 --nproc_per_node 8 --rdzv_backend c10d \\
        --rdzv_endpoint HOST:29500 -m dgnav.cli train --config configs/dgnav.yaml --profile full
"""

from __future__ import annotations

import os
from datetime import timedelta

import numpy as np
import torch
import torch.distributed as dist

from dgnav.errors import ConfigError


def setup(device: torch.device | None = None) -> bool:
    """Join the torchrun process group if there is one (NCCL for a CUDA ``device``, else gloo);
    True when distributed."""
    if dist.is_initialized():
        return True
    if int(os.environ.get("WORLD_SIZE", "1")) <= 1:
        return False
    device = torch.device("cpu") if device is None else torch.device(device)
    local = os.environ.get("LOCAL_RANK")
    if device.type == "cuda" and local is not None and device.index != int(local):
        raise ConfigError(f"torchrun's local rank {local} was given {device}: each rank needs its own GPU, "
                          f"cuda:$LOCAL_RANK; pass --device cuda (or auto) under torchrun")
    # a long timeout: rank 0 may collect Stage A rollouts for a long while before the first barrier
    if device.type == "cuda":
        torch.cuda.set_device(device)
        dist.init_process_group("nccl", timeout=timedelta(hours=12), device_id=device)
    else:
        dist.init_process_group("gloo", timeout=timedelta(hours=12))
    return True


def teardown() -> None:
    """Leave torchrun's process group, if joined (each rank, when its work is done; the ``dgnav``
    command does it on exit). A rank that exits with the group still up may abort in the group's
    destructor ("terminate called without an active exception": 3 of 18 two-rank gloo runs of the
    validation test's script here), and torchrun then stops the ranks still working."""
    if dist.is_initialized():
        dist.destroy_process_group()


def rank() -> int:
    return dist.get_rank() if dist.is_initialized() else 0


def world_size() -> int:
    return dist.get_world_size() if dist.is_initialized() else 1


def is_main() -> bool:
    return rank() == 0


def barrier() -> None:
    if dist.is_initialized():
        dist.barrier()


def padded(order: np.ndarray, world: int) -> np.ndarray:
    """An epoch's sample order padded with its first samples to a multiple of ``world``
    (DistributedSampler's ``drop_last=False``); unchanged for one process."""
    extra = -len(order) % world
    return order if not extra else np.concatenate([order, np.resize(order, extra)])


def share(batch: np.ndarray, world: int | None = None, r: int | None = None) -> np.ndarray:
    """Rank ``r``'s share of a global batch (every ``world``-th sample from the r-th); default: this rank's."""
    world = world_size() if world is None else world
    r = rank() if r is None else r
    return np.ascontiguousarray(batch[r::world])


class _Objective(torch.nn.Module):
    """A loss function as a module that holds the model (its parameters are the model's), so
    DistributedDataParallel sees every forward the loss makes."""

    def __init__(self, model: torch.nn.Module, batch_loss):
        super().__init__()
        self.model = model
        self.batch_loss = batch_loss

    def forward(self, idx: torch.Tensor) -> torch.Tensor:
        return self.batch_loss(idx)


def data_parallel(model: torch.nn.Module, batch_loss, unused_parameters: bool = True):
    """``batch_loss`` itself outside torchrun; under it, a DistributedDataParallel over the model
    and the loss (module doc), called like ``batch_loss``; ``unused_parameters``: DDP's
    ``find_unused_parameters`` (needed where a parameter may take no part in a loss; where every
    one does, False spares an autograd traversal each update, and DDP's warning that it found
    none). Build it after the model's weights are final for the start (e.g. restored on resume):
    DDP broadcasts rank 0's weights when built."""
    if not dist.is_initialized():
        return batch_loss
    if dist.get_backend() == "nccl":
        sync_batch_norm(model)
    # device_ids None: the module's one device (CPU or this rank's GPU) is used, and the batch's
    # sample indices stay on the CPU, where the loss looks its samples up
    return torch.nn.parallel.DistributedDataParallel(_Objective(model, batch_loss), device_ids=None,
                                                     find_unused_parameters=unused_parameters)


def sync_batch_norm(model: torch.nn.Module) -> torch.nn.Module:
    """Swap the model's BatchNorm layers (the view encoder's), in place, for
    :class:`torch.nn.SyncBatchNorm`: batch statistics over the global batch, as one process computes
    them, with the same parameters and buffers (an optimizer built over the model keeps them). Done
    under NCCL only: SyncBatchNorm runs on GPUs, so on gloo each rank normalises by its own share's
    statistics (DDP then keeps rank 0's running statistics) and 2 ranks match 1 process only for
    models without BatchNorm."""
    if isinstance(model, torch.nn.modules.batchnorm._BatchNorm):
        raise TypeError("sync_batch_norm swaps BatchNorm layers inside a model; got a BatchNorm layer itself")
    return torch.nn.SyncBatchNorm.convert_sync_batchnorm(model)


def _collective_device() -> torch.device:
    return torch.device("cuda", torch.cuda.current_device()) if dist.get_backend() == "nccl" else torch.device("cpu")


def gather_objects(obj) -> list:
    """Every rank's ``obj`` (picklable), in rank order, on every rank; ``[obj]`` outside torchrun."""
    if not dist.is_initialized():
        return [obj]
    out = [None] * dist.get_world_size()
    dist.all_gather_object(out, obj)
    return out


def shard_range(n: int) -> range:
    """This rank's contiguous share of ``n`` items, rank r of W taking [r n // W, (r + 1) n // W)
    (the shares of consecutive ranks are consecutive); ``range(n)`` outside torchrun."""
    r, world = rank(), world_size()
    return range(r * n // world, (r + 1) * n // world)


def gathered(parts: dict[str, list[np.ndarray]]) -> dict[str, np.ndarray]:
    """Each key's arrays, every rank's list in rank order, concatenated along the first axis, on
    every rank: with the ranks' outputs on their :func:`shard_range` shares, the outputs on all
    items in item order. Outside torchrun the rank's own lists, concatenated. A collective."""
    ranks = gather_objects(parts)
    return {key: np.concatenate([a for part in ranks for a in part[key]]) for key in parts}


def share_factors(counts) -> list[float]:
    """For each of this rank's ``counts`` (the items a loss term averages over), ``world * count /
    (the count summed over the ranks)``: a rank's mean times its factor, averaged over the ranks as
    DDP averages gradients, is the mean over the global batch's items (0 where no rank has any).
    1.0 each outside torchrun. A collective: every rank calls it with as many counts."""
    if not dist.is_initialized():
        return [1.0] * len(counts)
    world = dist.get_world_size()
    return [world * c / total if total else 0.0 for c, total in zip(counts, _summed(counts))]


def mean_over_ranks(value: float) -> float:
    """The mean of ``value`` over the ranks (itself outside torchrun); a collective."""
    if not dist.is_initialized():
        return value
    return _summed([value])[0] / dist.get_world_size()


def _summed(values) -> list[float]:
    """Each of ``values`` summed over the ranks (float64; a collective)."""
    t = torch.tensor([float(v) for v in values], dtype=torch.float64, device=_collective_device())
    dist.all_reduce(t)
    return t.tolist()


def all_true(flag: bool) -> bool:
    """True on every rank only if ``flag`` is True on every rank."""
    if not dist.is_initialized():
        return flag
    t = torch.tensor([1 if flag else 0], device=_collective_device())
    dist.all_reduce(t, op=dist.ReduceOp.MIN)
    return bool(t.item())
