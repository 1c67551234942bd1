"""Stage A (docs/design.md 2.4b): train the planner offline on recorded teacher rollouts.

Every recorded step is one sample: the planner sees the step's graph tokens (with its
rollout's panorama features and instruction words) and is trained with cross-entropy against
the teacher's choice (STOP or a ghost). No simulator runs. A mini-batch holds all steps of
``rollouts_per_batch`` shuffled rollouts (or packs of relabelled steps), so each panorama and
instruction is encoded once per batch rather than once per step (about 10x less work in the
panorama encoder). Optimisation: AdamW, a separate learning rate for the omegas (``omega_lr``),
gradient clipping, cosine decay, the resumable :func:`~dgnav.train.loop.fit` loop; geometric
dropout follows ``geo_dropout_p`` or, with ``geo_anneal``, rises linearly to it from epoch to
epoch. gamma is fixed (at gamma_fix) in the recorded rollouts, as the paper trains.

Reported per epoch on held-out rollouts (val_seen): loss and teacher-agreement accuracy. With
``select_best`` the planner kept is the epoch with the lowest val_seen loss (it overfits the
quick profile's 12k steps within a few epochs); val_unseen is never used for selection.

The loss, the cross-entropy with the teacher plus the sub-instruction pointer's term, is
:class:`~dgnav.train.stage_a_loss.StageALoss`.

With ``relabel_share`` > 0 the train steps also hold Stage A states relabelled for other goals,
each with its own generated instruction (:mod:`dgnav.train.relabel`).

The planner is built on the CPU (the seed gives the same initial weights everywhere) and trained on
``device`` (:mod:`dgnav.devices`), its batches collated there; the device and precision are not
part of the training config, so a run may be resumed on another device.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path

import torch

from dgnav.devices import check_precision, resolve_device
from dgnav.errors import ConfigError
from dgnav.model.graph_transformer import annealed_geo_dropout
from dgnav.model.policy import KIND, DGNavPlanner, PlannerConfig
from dgnav.train.loop import FitSpec, check_schedule, fit
from dgnav.train.stage_a_loss import StageALoss
from dgnav.train.step_metrics import evaluate_steps
from dgnav.train.step_samples import StepSamples
from dgnav.validation import check_field_types


@dataclass(frozen=True)
class PlannerTrainConfig:
    epochs: int = 3  # quick profile: val_seen loss is lowest at epoch 2 of 5; ~3.4 min an epoch on 2 cores
    rollouts_per_batch: int = 4  # a batch holds all steps of this many units (rollouts; ~35 steps)
    lr: float = 3e-4
    omega_lr: float = 3e-3  # the paper's 10x ratio (1e-4 vs 1e-5), scaled to our base rate
    weight_decay: float = 0.01
    grad_clip: float = 1.0
    geo_anneal: bool = False
    select_best: bool = False  # keep the epoch with the lowest val_seen loss instead of the last
    paraphrases: int = 20  # generated instructions per train path to draw from (dgnav.data.augment); 0 = none
    # the sub-instruction pointer's loss (with planner.sub_instruction_pointer); quick, seed 0: 0.25 gave
    # val_seen agreement 49.5 %, 1.0 gave 43.5 % (docs/findings.md, "Reading the current sub-instruction")
    pointer_weight: float = 0.25
    # the cosine decay stepped per "epoch" or per "update" after warmup_updates of linear warm-up
    # (dgnav.train.loop); both left out of saved configs at their defaults. Quick, seeds 0 / 1: "update"
    # with 100 warm-up updates gave val_seen loss 1.209 / 1.215 vs 1.240 / 1.258, SR 14.6 / 12.5 vs 11.7 / 20.0
    lr_schedule: str = "epoch"
    warmup_updates: int = 0
    # the share of Stage A's relabelled-goal steps (dgnav.train.relabel) added to the train steps, with
    # relabel_goals_per_step new goals per recorded step; 0 = none (left out of saved configs)
    relabel_share: float = 0.0
    relabel_goals_per_step: int = 1
    # augmented paths per train house (dgnav.data.augment_paths: the benchmark's sampler and instruction
    # generator in the train houses), recorded as the train paths and added to them; 0 = none (left out
    # of saved configs)
    augment_paths: int = 0
    seed: int = 0
    planner: PlannerConfig = field(default_factory=PlannerConfig)

    def __post_init__(self):
        check_field_types(self)
        if self.epochs < 1 or self.rollouts_per_batch < 1 or not self.lr > 0 or not self.omega_lr > 0:
            raise ConfigError("PlannerTrainConfig needs epochs, rollouts_per_batch >= 1 and positive learning rates")
        if self.weight_decay < 0 or not self.grad_clip > 0 or self.seed < 0:
            raise ConfigError(f"PlannerTrainConfig needs weight_decay >= 0, grad_clip > 0 and seed >= 0, got "
                              f"{self.weight_decay}, {self.grad_clip}, {self.seed}")
        if self.paraphrases < 0:
            raise ConfigError(f"PlannerTrainConfig.paraphrases must be >= 0, got {self.paraphrases}")
        if self.augment_paths < 0:
            raise ConfigError(f"PlannerTrainConfig.augment_paths must be >= 0, got {self.augment_paths}")
        if self.pointer_weight < 0:
            raise ConfigError(f"PlannerTrainConfig.pointer_weight must be >= 0, got {self.pointer_weight}")
        check_schedule(self.lr_schedule, self.warmup_updates, "PlannerTrainConfig")
        if not 0 <= self.relabel_share <= 1 or self.relabel_goals_per_step < 1:
            raise ConfigError(f"PlannerTrainConfig needs relabel_share in [0, 1] and relabel_goals_per_step >= 1, "
                              f"got {self.relabel_share}, {self.relabel_goals_per_step}")

    def to_dict(self) -> dict:
        """The config as saved; the options of ours are left out while off (``pointer_weight``
        without the pointer), so runs trained before they existed still match."""
        d = asdict(self) | {"planner": self.planner.to_dict()}
        if not self.planner.sub_instruction_pointer:
            del d["pointer_weight"]
        for key, default in (("lr_schedule", "epoch"), ("warmup_updates", 0), ("relabel_share", 0.0),
                             ("relabel_goals_per_step", 1), ("augment_paths", 0)):
            if d[key] == default:
                del d[key]
        return d


def train_planner(train: StepSamples, val: StepSamples, out_dir: str | Path,
                  config: PlannerTrainConfig | None = None, progress: bool = True, data: dict | None = None,
                  device="cpu", precision: str = "fp32") -> dict:
    """Stage A training; ``data`` (e.g. :func:`~dgnav.train.stage_a_data.stage_a_fingerprint`) is kept
    with the training config, so resuming or reusing a run on other data is refused. ``device``: a
    :mod:`dgnav.devices` setting (``train`` and ``val`` are moved there); ``precision``: "fp32" or
    "bf16" (autocast, CUDA only)."""
    cfg = config or PlannerTrainConfig()
    device = resolve_device(device)
    check_precision(precision, device)
    torch.manual_seed(cfg.seed)
    model = DGNavPlanner(cfg.planner)
    model.to(device)
    train.to(device)
    val.to(device)

    def start_epoch(epoch: int) -> None:
        train.draw_instructions(cfg.seed, epoch)
        if cfg.geo_anneal:  # rises linearly per epoch from 0 to geo_dropout_p (one epoch: at p)
            model.graph.geo_dropout_p = annealed_geo_dropout(epoch, cfg.epochs - 1, cfg.planner.geo_dropout_p)

    batch_loss = StageALoss(model, train, cfg)
    train_config = cfg.to_dict() | ({"data": data} if data else {})
    spec = FitSpec(KIND, cfg.planner.to_dict(), train_config, cfg.epochs, cfg.rollouts_per_batch, cfg.lr,
                   cfg.weight_decay, cfg.seed, "planner.pt", grad_clip=cfg.grad_clip, optimizer="adamw",
                   select_min="val_loss" if cfg.select_best else None, schedule=cfg.lr_schedule,
                   warmup_updates=cfg.warmup_updates)

    def report() -> dict:  # per epoch: held-out loss and agreement, and every layer's omegas in use
        row = {f"val_{k}": v for k, v in evaluate_steps(model, val).items()} | model.graph.omega_values()
        if cfg.geo_anneal:
            row["geo_dropout_p"] = model.graph.geo_dropout_p  # the epoch's, on the annealing schedule
        return row

    return fit(model, len(train.units), batch_loss, report, out_dir, spec, progress,
               summary=lambda r: f"val loss {r['val_loss']:.3f}, teacher agreement {r['val_accuracy']:.3f}",
               param_groups=model.param_groups(cfg.lr, cfg.omega_lr), describe_batch=train.describe_units,
               on_epoch_start=start_epoch, precision=precision)

