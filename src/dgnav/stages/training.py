"""Training stages: a planner run from ``configs/<name>.yaml`` (Stage A, then DAgger when the
config asks), once or per training seed."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import yaml

from dgnav.errors import ConfigError
from dgnav.io import atomic_write_bytes, json_safe
from dgnav.profiles import get_profile
from dgnav.provenance import git_commit
from dgnav.run_paths import RunPaths
from dgnav.train.stage_a_data import stage_a_fingerprint, stage_a_samples


def stage_a_options(train_cfg) -> tuple:
    """The arguments of :func:`~dgnav.train.stage_a_data.stage_a_samples` after (paths, dataset, workers,
    seed, progress) that a :class:`~dgnav.train.stage_a_training.PlannerTrainConfig` asks for."""
    return (train_cfg.planner.text_layer, train_cfg.paraphrases, train_cfg.planner.sub_instruction_pointer,
            train_cfg.relabel_share, train_cfg.relabel_goals_per_step, train_cfg.augment_paths)


def train_run(profile: str, config_path: str | Path, resume: bool = False, workers: int = 2,
              progress: bool = True, seed: int | None = None, device: str | None = None,
              precision: str | None = None) -> dict:
    """Stage A (and DAgger when the config asks) for one run config; returns its last epoch row.

    ``seed`` (default: the config's) is the training seed; a seed other than 0 trains into
    ``planners/<name>_seed<k>`` on the same Stage A recordings (:meth:`RunConfig.with_training_seed`).
    ``device`` and ``precision`` (default: the config's ``device``, ``auto``, and ``precision``) say
    where the planner, its batches and the instruction encoder run (:mod:`dgnav.devices`); under
    torchrun each rank takes its own GPU. The Stage A recordings are made by CPU worker processes."""
    from dgnav.config import load_run_config
    from dgnav.devices import check_precision, resolve_device
    from dgnav.train.stage_a_training import train_planner

    run = load_run_config(config_path)
    field = "--device" if device is not None else "RunConfig.device"
    device = resolve_device(run.device if device is None else device, field)
    precision = check_precision(run.precision if precision is None else precision, device,
                                "--precision" if precision is not None else "RunConfig.precision")
    run = run.with_training_seed(run.train.seed if seed is None else seed)  # its folder: <name>[_seed<k>]
    paths = RunPaths(profile)
    out = paths.planner_dir(run.name)
    if (out / "last.pt").exists() and not resume and not (out / "planner.pt").exists():
        raise ConfigError(f"{out} holds an unfinished run; pass resume=True (--resume) to continue it, "
                          f"or delete the folder")
    train_cfg, sizes = run.train, get_profile(profile)
    if sizes.planner_epochs is not None:  # smoke: CI-sized
        train_cfg = dataclasses.replace(train_cfg, epochs=sizes.planner_epochs)
    if sizes.max_paraphrases is not None and train_cfg.paraphrases > sizes.max_paraphrases:
        train_cfg = dataclasses.replace(train_cfg, paraphrases=sizes.max_paraphrases)
    data = stage_a_fingerprint(paths, run.dataset, run.seed, train_cfg.augment_paths)
    finished = _finished_history(out, train_cfg, data)
    if finished is not None and run.dagger is None:  # trained already, same config and data: reuse it
        return {"name": run.name, "reused": True, **finished["epochs"][-1]}
    from dgnav.train import distributed

    distributed.setup(device)  # a no-op outside torchrun; NCCL for a CUDA device, else gloo
    options = stage_a_options(train_cfg)
    if distributed.is_main():  # rank 0 records the config and collects; the others then read the shards
        record_run(out, dataclasses.replace(run, train=train_cfg), profile, device, precision, distributed.world_size())
        train, val = stage_a_samples(paths, run.dataset, workers, run.seed, progress, *options, device=device)
    distributed.barrier()
    if not distributed.is_main():
        train, val = stage_a_samples(paths, run.dataset, workers, run.seed, False, *options, device=device)
    history = train_planner(train, val, out, train_cfg, progress=progress, data=data, device=device,
                            precision=precision)
    result = {"name": run.name, "train_steps": len(train), "val_steps": len(val), **history["epochs"][-1]}
    if run.dagger is not None and distributed.is_main():  # DAgger runs on one process
        from dgnav.data.store import Benchmark
        from dgnav.mapping.waypoints import load_predictor
        from dgnav.model.policy import load_planner
        from dgnav.model.view_encoder import load_view_encoder
        from dgnav.train.run_models import words_lookup
        from dgnav.train.stage_b import dagger

        bench = Benchmark(paths.benchmark)
        predictor = load_predictor(paths.predictor, device)
        planner = load_planner(out / "planner.pt", device)
        dag = dagger(planner, load_view_encoder(paths.view_encoder, device), lambda s: predictor, bench,
                     bench.episodes(run.dataset, "train"), words_lookup(paths, planner.config.text_layer, device),
                     out / "dagger", run.dagger,
                     progress=progress, val_episodes=bench.episodes(run.dataset, "val_seen"), precision=precision,
                     references=bench.gt_locations(run.dataset, "train") if run.dagger.teacher == "ndtw" else None)
        result["dagger"] = dag["iterations"][-1]
    return result


def record_run(out: Path, run, profile: str, device, precision: str, ranks: int = 1) -> None:
    """Write ``out/config.yaml``: the run as trained (``run`` with the profile's sizes applied), its
    device, precision, profile, git commit and ranks (when > 1). A resumed run keeps the record
    of the run it continues (its ``last.pt`` is checked against the same training config)."""
    path = out / "config.yaml"
    if (out / "last.pt").exists() and path.exists():
        return
    record = {**run.to_dict(), "device": str(device), "precision": precision, "profile": profile,
              "git_commit": git_commit()} | ({"ranks": ranks} if ranks > 1 else {})
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, yaml.safe_dump(record, sort_keys=False).encode())


def train_seeds(profile: str, config_path: str | Path, seeds=None, resume: bool = True, workers: int = 2,
                progress: bool = True, device: str | None = None, precision: str | None = None) -> dict[int, dict]:
    """:func:`train_run` once per training seed (default: the profile's ``training_seeds``);
    returns seed -> its result."""
    seeds = training_seeds(profile) if seeds is None else seeds
    return {s: train_run(profile, config_path, resume, workers, progress, seed=s, device=device, precision=precision)
            for s in seeds}


def training_seeds(profile: str) -> tuple[int, ...]:
    return tuple(get_profile(profile).training_seeds)


def _finished_history(out: Path, train_cfg, data: dict) -> dict | None:
    """The history of a finished planner run in ``out`` trained with ``train_cfg`` on ``data``
    (a Stage A fingerprint), else None."""
    path = out / "history.json"
    if not (out / "planner.pt").exists() or not path.exists():
        return None
    history = json.loads(path.read_text())
    same = history.get("config") == json.loads(json.dumps(json_safe(train_cfg.to_dict() | {"data": data})))
    return history if same and len(history.get("epochs", [])) == train_cfg.epochs else None
