"""A resumable epoch loop that knows nothing of the model (after minGPT's trainer).

``fit`` shuffles sample indices each epoch, calls ``batch_loss(indices)`` per mini-batch,
steps Adam or AdamW (optional gradient clipping) with cosine decay, then calls ``evaluate()``
for the epoch's report. The decay is stepped once an epoch (``FitSpec.schedule`` "epoch": epoch e
trains at lr * (1 + cos(pi e / E)) / 2) or once an update ("update": a linear warm-up over
``warmup_updates``, then a cosine from lr to 0 over the remaining updates, the usual recipe for
transformers). After every epoch ``out_dir/last.pt`` (model, optimizer, scheduler, RNG states, history) and
``history.json`` are written atomically (plus ``metrics.jsonl`` and TensorBoard scalars,
:mod:`dgnav.train.run_log`); a killed run restarts from ``last.pt`` and ends with
the same model as an uninterrupted one. The final model is saved as ``out_dir/<final_name>``:
the last epoch's, or with ``select_min`` the epoch with the lowest validation value (kept as
``best.pt`` along the way; selection on a validation split, never on the reported one; a run in
which no epoch's value is finite stops with a :class:`DgnavError`). A resumed run first brings
``history.json`` and the logs up to ``last.pt`` (a kill between them left them an epoch behind).

Under ``torchrun`` (:mod:`dgnav.train.distributed`) each global batch of ``batch_size`` per
rank is dealt out to the ranks as DistributedSampler does, the loss runs inside
DistributedDataParallel (which averages the gradients across ranks), and rank 0 alone writes.

The model trains on the device it is on (:mod:`dgnav.devices`; ``batch_loss`` puts its batches
there); with ``precision`` "bf16" (CUDA only) the loss's forward passes run under bf16 autocast.

Training runs with PyTorch's deterministic algorithms (:func:`deterministic_algorithms`): with
more than one thread, the CPU backward of indexing with index tensors otherwise adds its terms in
whatever order the threads reach them, so two runs of the same config on the same data differed
from the first update on whenever another process shared the cores.
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch.nn.attention import SDPBackend, sdpa_kernel
from tqdm.auto import tqdm

from dgnav import checkpoint as ckpt_io
from dgnav.devices import autocast, check_precision, module_device
from dgnav.errors import ConfigError, DgnavError
from dgnav.io import json_safe, write_json
from dgnav.train import distributed
from dgnav.train.run_log import RunLog
from dgnav.validation import differing_keys


@dataclass(frozen=True)
class FitSpec:
    kind: str  # checkpoint kind, e.g. "waypoint_predictor"
    model_config: dict
    train_config: dict  # must match on resume
    epochs: int
    batch_size: int
    lr: float
    weight_decay: float
    seed: int
    final_name: str
    grad_clip: float | None = None  # max global gradient norm
    max_bad_batches: int = 5  # consecutive non-finite losses before the run stops
    optimizer: str = "adam"  # or "adamw" (decoupled weight decay)
    select_min: str | None = None  # keep the epoch with the lowest value of this report key (e.g. "val_loss")
    schedule: str = "epoch"  # cosine stepped per "epoch", or per "update" after a linear warm-up (module doc)
    warmup_updates: int = 0  # with schedule "update"
    # under torchrun: DDP's find_unused_parameters, for a model whose options may leave a head out of
    # the loss (the planner); False for one whose every parameter is in every loss (an extra autograd pass less)
    unused_parameters: bool = True

    def __post_init__(self):
        check_schedule(self.schedule, self.warmup_updates, "FitSpec")


def step_schedule(sched) -> None:
    """``sched.step()``, also where no update came before it (a skipped batch, or an epoch whose every
    batch was skipped, still uses up its place in the schedule: on purpose, so torch's warning that
    the scheduler stepped before the optimizer does not apply)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", r"Detected call of `lr_scheduler.step\(\)` before")
        sched.step()


def check_schedule(schedule: str, warmup_updates: int, owner: str) -> None:
    if schedule not in ("epoch", "update"):
        raise ConfigError(f"{owner}: the learning-rate schedule must be 'epoch' or 'update', got {schedule!r}")
    if warmup_updates < 0 or (warmup_updates and schedule != "update"):
        raise ConfigError(f"{owner}: warmup_updates ({warmup_updates}) must be >= 0 and needs the 'update' schedule")


def update_lr_factor(update: int, total: int, warmup: int) -> float:
    """The learning-rate factor of update ``update`` (0-based) of ``total`` with schedule "update":
    (update + 1) / warmup during the warm-up, then (1 + cos(pi u / (total - warmup))) / 2 with u the
    updates since the warm-up ended."""
    if update < warmup:
        return (update + 1) / warmup
    return 0.5 * (1.0 + float(np.cos(np.pi * (update - warmup) / max(total - warmup, 1))))


@contextmanager
def deterministic_algorithms(device: torch.device | None = None) -> Iterator[None]:
    """PyTorch's deterministic kernels inside the block, the caller's setting restored after.
    ``warn_only``: an op with no deterministic kernel (some CUDA ones) warns instead of failing.

    With ``device`` a GPU, scaled-dot-product attention is also held to its math kernel in the
    block: the flash, memory-efficient and cuDNN kernels keep nondeterministic backwards under
    ``warn_only`` (PyTorch only warns of them); the math kernel is plain matrix products and a
    softmax. The setting is global, so a CPU model in the block would obey it too: it is taken for
    a GPU model only, and the CPU's choice of kernels never changes."""
    before = torch.are_deterministic_algorithms_enabled(), torch.is_deterministic_algorithms_warn_only_enabled()
    torch.use_deterministic_algorithms(True, warn_only=True)
    on_gpu = device is not None and torch.device(device).type == "cuda"
    try:
        with sdpa_kernel([SDPBackend.MATH]) if on_gpu else nullcontext():
            yield
    finally:
        torch.use_deterministic_algorithms(before[0], warn_only=before[1])


def deterministic_training(train: Callable) -> Callable:
    """Decorator of ``train(model, ...)``: the call runs in :func:`deterministic_algorithms` on the
    device of ``model`` (the first argument)."""
    @functools.wraps(train)
    def wrapped(model, *args, **kwargs):
        with deterministic_algorithms(module_device(model)):
            return train(model, *args, **kwargs)
    return wrapped


@deterministic_training
def fit(model: torch.nn.Module, n_samples: int, batch_loss: Callable[[torch.Tensor], torch.Tensor],
        evaluate: Callable[[], dict], out_dir: str | Path, spec: FitSpec, progress: bool = True,
        summary: Callable[[dict], str] | None = None, param_groups: list[dict] | None = None,
        describe_batch: Callable[[torch.Tensor], str] | None = None,
        on_epoch_start: Callable[[int], None] | None = None, precision: str = "fp32") -> dict:
    """Train ``model`` (see the module doc). ``param_groups`` (optional) gives optimizer groups with
    their own learning rates; a batch with a non-finite loss is skipped and counted, and
    ``spec.max_bad_batches`` in a row stop the run with a :class:`DgnavError` naming the batch
    (``describe_batch``). ``precision``: "fp32" or "bf16" (autocast, CUDA only)."""
    device = module_device(model)
    check_precision(precision, device)
    out_dir = Path(out_dir)
    torch.manual_seed(spec.seed + distributed.rank())  # dropout differs across ranks; rank 0 = one process
    rng = np.random.default_rng(spec.seed)  # the sample order: the same on every rank
    groups = param_groups or [{"params": [p for p in model.parameters() if p.requires_grad]}]
    if spec.optimizer not in ("adam", "adamw"):
        raise ConfigError(f"FitSpec.optimizer must be 'adam' or 'adamw', got {spec.optimizer!r}")
    opt_class = torch.optim.AdamW if spec.optimizer == "adamw" else torch.optim.Adam
    opt = opt_class(groups, lr=spec.lr, weight_decay=spec.weight_decay)
    per_rank, world = spec.batch_size, distributed.world_size()
    updates = -(-n_samples // (per_rank * world)) * spec.epochs  # batches in the whole run
    per_update = spec.schedule == "update"  # else the cosine steps once an epoch
    if per_update:
        sched = torch.optim.lr_scheduler.LambdaLR(
            opt, lambda u: update_lr_factor(u, updates, spec.warmup_updates))
    else:
        sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=spec.epochs)
    history, start = {"config": spec.train_config, "epochs": []}, 0
    last = out_dir / "last.pt"
    if last.exists():
        state = ckpt_io.load_checkpoint(last, spec.kind)
        if state["train_config"] != spec.train_config:
            raise ConfigError(f"{last}: written with another training config or on other data (differs at "
                              f"{', '.join(differing_keys(state['train_config'], spec.train_config))}); use a "
                              f"new run folder or delete it")
        model.load_state_dict(state["model"])
        opt.load_state_dict(state["optimizer"])
        sched.load_state_dict(state["scheduler"])
        ranks = state.get("rng_ranks") or [state["rng"]]
        if len(ranks) != distributed.world_size():
            raise ConfigError(f"{last}: written by {len(ranks)} rank(s), resumed with {distributed.world_size()}; "
                              f"resume with the same number of ranks")
        ckpt_io.restore_rng(ranks[distributed.rank()], rng)  # each rank its own torch / python state
        history, start = state["history"], state["step"]
    log = RunLog(out_dir) if distributed.is_main() else None
    if log is not None and start:  # a kill after last.pt may have left these an epoch behind it
        write_json(out_dir / "history.json", json_safe(history))
        log.catch_up([(row["epoch"], row) for row in history["epochs"]])
    params = [p for p in model.parameters() if p.requires_grad]
    objective = distributed.data_parallel(model, batch_loss, spec.unused_parameters)  # batch_loss outside torchrun
    bad_in_row = 0  # consecutive non-finite batches, across epochs
    for epoch in range(start, spec.epochs):
        if on_epoch_start is not None:
            on_epoch_start(epoch)  # e.g. schedules that depend on the epoch (resumes restore them)
        model.train()
        # the same on every rank (same seed and RNG state), padded to a multiple of the ranks
        order = distributed.padded(rng.permutation(n_samples), world)
        losses, bad = [], 0
        bar = tqdm(range(0, len(order), per_rank * world), desc=f"{spec.kind} epoch {epoch + 1}/{spec.epochs}",
                   disable=not progress or not distributed.is_main(), leave=False)
        for i in bar:
            idx = torch.from_numpy(distributed.share(order[i:i + per_rank * world], world))
            with autocast(device, precision):
                loss = objective(idx) if len(idx) else None
            opt.zero_grad()
            if not distributed.all_true(loss is None or bool(torch.isfinite(loss))):
                if objective is not batch_loss and loss is not None:
                    loss.backward()  # DDP waits for every forward's backward: let it finish, then drop it
                    opt.zero_grad()
                bad, bad_in_row = bad + 1, bad_in_row + 1
                if bad_in_row >= spec.max_bad_batches:
                    what = describe_batch(idx) if describe_batch else f"samples {idx.tolist()}"
                    raise DgnavError(f"{spec.kind}: {bad_in_row} non-finite losses in a row (last batch: {what})")
                if per_update:
                    step_schedule(sched)  # a skipped batch still uses up its update's place in the schedule
                continue
            bad_in_row = 0
            if loss is not None:
                loss.backward()  # under torchrun DDP averages the gradients across ranks here
                losses.append(distributed.mean_over_ranks(loss.item()))  # the global batch's loss
            if spec.grad_clip:
                torch.nn.utils.clip_grad_norm_(params, spec.grad_clip)
            opt.step()
            if per_update:
                sched.step()
            bar.set_postfix(loss=f"{np.mean(losses[-20:]):.3f}" if losses else "-")
        if not per_update:
            step_schedule(sched)
        row = {"epoch": epoch + 1, "train_loss": float(np.mean(losses)) if losses else float("nan"),
               "bad_batches": bad, **evaluate()}
        history["epochs"].append(row)
        rng_ranks = distributed.gather_objects(ckpt_io.rng_state(rng))  # a collective: every rank calls it
        # every rank keeps the same history (their validation rows are equal), so every rank knows
        # the best epoch at the end; only rank 0 writes files
        best = bool(spec.select_min) and row[spec.select_min] < history.get("best", {}).get("value", float("inf"))
        if best:  # (a NaN never compares less, so a non-finite epoch is never the best)
            history["best"] = {"epoch": epoch + 1, "key": spec.select_min, "value": row[spec.select_min]}
        if distributed.is_main():
            if progress and summary is not None:
                tqdm.write(f"epoch {epoch + 1}: train loss {row['train_loss']:.3f}, {summary(row)}")
            if best:
                ckpt_io.save_checkpoint(out_dir / "best.pt", {"kind": spec.kind, "model": model.state_dict(),
                                                              "model_config": spec.model_config, "step": epoch + 1})
            ckpt_io.save_checkpoint(last, {
                "kind": spec.kind, "model": model.state_dict(), "model_config": spec.model_config,
                "train_config": spec.train_config, "optimizer": opt.state_dict(), "scheduler": sched.state_dict(),
                "step": epoch + 1, "rng": rng_ranks[0], "rng_ranks": rng_ranks, "history": history})
            write_json(out_dir / "history.json", json_safe(history))
            log.log(epoch + 1, row)  # after the checkpoint: a resumed run never logs an epoch twice
        distributed.barrier()
    if log is not None:
        log.close()
    if spec.select_min and "best" not in history:
        raise DgnavError(f"{out_dir}: no epoch had a finite {spec.select_min} to select on "
                         f"({[row[spec.select_min] for row in history['epochs']]}); last.pt holds the last epoch")
    final = ckpt_io.load_checkpoint(out_dir / "best.pt" if spec.select_min else last, spec.kind)
    if distributed.is_main() and (start < spec.epochs or not (out_dir / spec.final_name).exists()):
        # (a finished run called again leaves its final file, and so its sha256, unchanged)
        ckpt_io.save_checkpoint(out_dir / spec.final_name, {**{k: final[k] for k in ("kind", "model", "model_config",
                                                                                      "step")}, "history": history})
    distributed.barrier()
    model.load_state_dict(final["model"])
    return history
