"""Run configuration: one YAML file per trained model, loaded into frozen dataclasses.

    name: dgnav                 # run folder: runs/<profile>/planners/<name>/
    dataset: R2R_CE
    planner: {preset: dgnav, node_gating: false, geo_dropout_p: 0.0}
    train: {epochs: 8, lr: 0.0003, geo_anneal: false}
    dagger: {iterations: 0}     # 0: Stage A only
    seed: 0
    device: auto                # auto (CUDA when present), cpu, cuda or cuda:N (dgnav.devices)
    precision: fp32             # or bf16: autocast on CUDA only

``planner.preset`` picks :meth:`PlannerConfig.preset`; other planner keys override it. Unknown
keys anywhere fail with a :class:`ConfigError` naming them; so do invalid values (each
dataclass validates itself). The profile is not part of the file: it comes from the command
line or ``DGNAV_PROFILE``. ``device`` and ``precision`` say where the run trains (``dgnav train
--device`` / ``--precision`` override them); they are not part of the training config that a
finished or resumed run is matched on, and the device a run trained on is recorded in its
``config.yaml``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field, fields
from pathlib import Path

import yaml

from dgnav.data.store import PLANNING_STEPS, TEACHERS
from dgnav.devices import check_device, check_precision
from dgnav.errors import ConfigError
from dgnav.model.policy import PlannerConfig
from dgnav.train.stage_a_training import PlannerTrainConfig
from dgnav.train.stage_b import DAggerConfig
from dgnav.validation import check_field_types


@dataclass(frozen=True)
class RunConfig:
    name: str
    dataset: str = "R2R_CE"
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    train: PlannerTrainConfig = field(default_factory=PlannerTrainConfig)
    dagger: DAggerConfig | None = None
    seed: int = 0
    device: str = "auto"  # a dgnav.devices setting; checked for CUDA when the run starts
    precision: str = "fp32"  # or "bf16" (autocast, CUDA only)

    def __post_init__(self):
        check_field_types(self)
        if not self.name or "/" in self.name or "\\" in self.name or self.name in (".", ".."):
            raise ConfigError(f"RunConfig.name must be a plain folder name, got {self.name!r}")
        if self.seed < 0:
            raise ConfigError(f"RunConfig.seed must be >= 0, got {self.seed}")
        if self.dataset not in ("R2R_CE", "RxR_CE"):
            raise ConfigError(f"RunConfig.dataset must be R2R_CE or RxR_CE, got {self.dataset!r}")
        check_device(self.device, "RunConfig.device")
        check_precision(self.precision, field="RunConfig.precision")
        if self.precision == "bf16" and self.device == "cpu":
            raise ConfigError("RunConfig.precision 'bf16' autocasts on CUDA only; RunConfig.device is 'cpu'")

    def with_training_seed(self, seed: int) -> RunConfig:
        """The same run trained with another seed (initialisation, batch order, DAgger), into
        ``planners/<name>_seed<k>`` (:func:`seed_run_name`, also where the config's own seed is k);
        the Stage A data keep ``self.seed``."""
        name = seed_run_name(self.name, seed)
        if seed == self.train.seed and name == self.name:
            return self
        dagger = None if self.dagger is None else dataclasses.replace(self.dagger, seed=seed)
        return dataclasses.replace(self, name=name,
                                   train=dataclasses.replace(self.train, seed=seed), dagger=dagger)

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self) | {"planner": self.planner.to_dict()}
        d["train"].pop("planner")
        return d


def seed_run_name(name: str, seed: int) -> str:
    """The planner folder of run ``name`` trained with ``seed``: ``name`` for seed 0, else ``name_seed<k>``."""
    return name if seed == 0 else f"{name}_seed{seed}"


def _check_keys(cls, data, where: str, fixed: dict) -> None:
    """``data`` is a mapping of ``cls``'s fields, less those of ``fixed``."""
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a mapping, got {type(data).__name__}")
    known = {f.name for f in fields(cls)} - set(fixed)
    unknown = sorted(set(data) - known)
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {unknown}; known: {sorted(known)}")


def _build(cls, data, where: str, fixed: dict | None = None):
    """``cls(**data, **fixed)``; keys of ``fixed`` are set by the file's other sections, not here."""
    fixed = fixed or {}
    _check_keys(cls, data, where, fixed)
    try:
        return cls(**data, **fixed)
    except (TypeError, ConfigError) as exc:
        raise ConfigError(f"{where}: {exc}") from exc


def load_run_config(path: str | Path) -> RunConfig:
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such run config file")
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: not valid UTF-8 YAML ({exc})") from exc
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level")
    data = dict(data)
    planner = data.pop("planner", {}) or {}
    if not isinstance(planner, dict):
        raise ConfigError(f"{path}: planner: expected a mapping")
    planner = dict(planner)
    preset = planner.pop("preset", "dgnav")
    _check_keys(PlannerConfig, planner, f"{path}: planner", {})
    try:
        planner_cfg = dataclasses.replace(PlannerConfig.preset(preset), **planner)
    except (TypeError, ConfigError) as exc:
        raise ConfigError(f"{path}: planner: {exc}") from exc
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"{path}: seed must be an integer >= 0, got {seed!r}")
    train_data = data.pop("train", {}) or {}
    if not isinstance(train_data, dict):
        raise ConfigError(f"{path}: train: expected a mapping")
    train = _build(PlannerTrainConfig, train_data, f"{path}: train", {"planner": planner_cfg, "seed": seed})
    dagger_data = data.pop("dagger", None) or {}
    if not isinstance(dagger_data, dict):
        raise ConfigError(f"{path}: dagger: expected a mapping")
    dagger = None
    _check_keys(DAggerConfig, dagger_data, f"{path}: dagger", {"seed": seed})  # also with iterations 0
    if dagger_data.get("iterations", 0):
        dataset = data.get("dataset", "R2R_CE")
        defaults = {"teacher": TEACHERS.get(dataset, "spl"), "max_planning_steps": PLANNING_STEPS.get(dataset, 15)}
        dagger = _build(DAggerConfig, defaults | dagger_data, f"{path}: dagger", {"seed": seed})
    run = _build(RunConfig, data, str(path), {"planner": planner_cfg, "train": train, "dagger": dagger})
    return run
