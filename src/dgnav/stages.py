"""The stages of the experiment, as the notebooks and the ``dgnav`` command call them.

Each stage reads and writes under ``runs/<profile>/`` (:class:`~dgnav.train.pipeline.RunPaths`),
reuses what is already there when its config matches, and returns a small dict of results:

* :func:`pretrain_waypoints`     -> waypoints/predictor.pt, metrics on val_unseen (+ oracle)
* :func:`pretrain_view_encoder`  -> view_encoder/view_encoder.pt, accuracy on val_unseen views
* :func:`train_run`              -> planners/<name>/planner.pt from configs/<name>.yaml
* :func:`evaluate_run`           -> eval/<name>/<tag>/records.jsonl and summary.json
* :func:`evaluate_many`          -> the same for each gamma config of an ablation table
* :func:`calibrate_sigma`        -> sigma_stats.json from a run's val_seen sigma_t
* :func:`agreement_run`          -> a planner's teacher agreement on val_seen rollouts, true and shuffled words
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
from pathlib import Path

import yaml

from dgnav.errors import ConfigError
from dgnav.io import json_safe, write_json
from dgnav.train.pipeline import SIZES, ModelSpec, RunPaths, stage_a_fingerprint, stage_a_samples

# poses per scene (train, val_unseen); quick: 36 train houses x 70 (~2.5k pairs, as many as the
# 12 x 200 it had before it had more houses), 4 val_unseen houses x 50
WAYPOINT_POSES = {"smoke": (16, 8), "quick": (70, 50), "full": (300, 75)}
VIEW_POSES = {"smoke": (4, 2), "quick": (14, 10), "full": (60, 15)}  # panoramas of 12 views


def pretrain_waypoints(profile: str, seed: int = 0, poses: int | None = None, epochs: int | None = None,
                       workers: int = 2, progress: bool = True) -> dict:
    from dgnav.mapping.waypoint_data import WaypointDataConfig, generate_pairs
    from dgnav.train.waypoints import WaypointTrainConfig, oracle_metrics, train_waypoint_predictor

    paths = RunPaths(profile)
    out = paths.base / "waypoints"
    n = dict(zip(("train", "val_unseen"), (poses, max(poses // 4, 8)) if poses else WAYPOINT_POSES[profile]))
    pairs = {split: generate_pairs(paths.benchmark, split, out / f"pairs_{split}.npz",
                                   WaypointDataConfig(poses_per_scene=n[split], seed=seed), workers=workers,
                                   progress=progress)
             for split in n}
    config = WaypointTrainConfig.for_profile(profile, seed=seed, **({"epochs": epochs} if epochs else {}))
    history = train_waypoint_predictor(pairs["train"], pairs["val_unseen"], out, config, progress=progress)
    result = {"learned": {k[4:]: v for k, v in history["epochs"][-1].items() if k.startswith("val_")},
              "oracle": oracle_metrics(pairs["val_unseen"]), "seed": seed, "history": history["epochs"]}
    write_json(out / "metrics.json", json_safe(result))
    return result


def pretrain_view_encoder(profile: str, seed: int = 0, poses: int | None = None, epochs: int | None = None,
                          workers: int = 2, progress: bool = True) -> dict:
    from dgnav.data.view_labels import ViewDataConfig, generate_views
    from dgnav.train.view_encoder import ViewTrainConfig, train_view_encoder

    paths = RunPaths(profile)
    out = paths.base / "view_encoder"
    n = dict(zip(("train", "val_unseen"), (poses, max(poses // 4, 2)) if poses else VIEW_POSES[profile]))
    views = {split: generate_views(paths.benchmark, split, out / f"views_{split}.npz",
                                   ViewDataConfig(poses_per_scene=n[split], seed=seed), workers=workers,
                                   progress=progress)
             for split in n}
    config = ViewTrainConfig.for_profile(profile, seed=seed, **({"epochs": epochs} if epochs else {}))
    history = train_view_encoder(views["train"], views["val_unseen"], out, config, progress=progress)
    result = {"val_unseen": {k[4:]: v for k, v in history["epochs"][-1].items() if k.startswith("val_")},
              "seed": seed, "history": history["epochs"]}
    write_json(out / "metrics.json", json_safe(result))
    return result


def train_run(profile: str, config_path: str | Path, resume: bool = False, workers: int = 2,
              progress: bool = True, seed: int | None = None) -> dict:
    """Stage A (and DAgger when the config asks) for one run config; returns its last epoch row.

    ``seed`` (default: the config's) is the training seed; a seed other than 0 trains into
    ``planners/<name>_seed<k>`` on the same Stage A recordings (:meth:`RunConfig.with_training_seed`)."""
    from dgnav.config import load_run_config
    from dgnav.train.planner import train_planner

    run = load_run_config(config_path)
    if seed is not None:
        run = run.with_training_seed(seed)
    paths = RunPaths(profile)
    out = paths.planner_dir(run.name)
    if (out / "last.pt").exists() and not resume and not (out / "planner.pt").exists():
        raise ConfigError(f"{out} holds an unfinished run; pass resume=True (--resume) to continue it, "
                          f"or delete the folder")
    train_cfg = run.train
    if profile == "smoke":  # CI-sized
        train_cfg = dataclasses.replace(train_cfg, epochs=SIZES["smoke"]["epochs"])
    if train_cfg.paraphrases > SIZES[profile].get("max_paraphrases", train_cfg.paraphrases):
        train_cfg = dataclasses.replace(train_cfg, paraphrases=SIZES[profile]["max_paraphrases"])
    data = stage_a_fingerprint(paths, run.dataset, run.seed)
    finished = _finished_history(out, train_cfg, data)
    if finished is not None and run.dagger is None:  # trained already, same config and data: reuse it
        return {"name": run.name, "reused": True, **finished["epochs"][-1]}
    from dgnav.train import distributed

    distributed.setup()  # a no-op outside torchrun
    options = (train_cfg.planner.text_layer, train_cfg.paraphrases, train_cfg.mirror_p > 0,
               train_cfg.planner.sub_instruction_pointer, train_cfg.relabel_share, train_cfg.relabel_goals_per_step,
               train_cfg.relabel_packs)
    if distributed.is_main():  # rank 0 records the config and collects; the others then read the shards
        out.mkdir(parents=True, exist_ok=True)
        commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
        (out / "config.yaml").write_text(yaml.safe_dump({**run.to_dict(), "profile": profile, "git_commit": commit},
                                                        sort_keys=False))
        train, val = stage_a_samples(paths, run.dataset, workers, run.seed, progress, *options)
    distributed.barrier()
    if not distributed.is_main():
        train, val = stage_a_samples(paths, run.dataset, workers, run.seed, False, *options)
    history = train_planner(train, val, out, train_cfg, progress=progress, data=data)
    result = {"name": run.name, "train_steps": len(train), "val_steps": len(val), **history["epochs"][-1]}
    if run.dagger is not None and distributed.is_main():  # DAgger runs on one process
        from dgnav.data.store import Benchmark
        from dgnav.mapping.waypoints import load_predictor
        from dgnav.model.view_encoder import load_view_encoder
        from dgnav.train.imitation import dagger
        from dgnav.train.pipeline import words_lookup
        from dgnav.train.planner import load_planner

        bench = Benchmark(paths.benchmark)
        predictor = load_predictor(paths.predictor)
        planner = load_planner(out / "planner.pt")
        dag = dagger(planner, load_view_encoder(paths.view_encoder), lambda s: predictor, bench,
                     bench.episodes(run.dataset, "train"), words_lookup(paths, planner.config.text_layer),
                     out / "dagger", run.dagger,
                     progress=progress, val_episodes=bench.episodes(run.dataset, "val_seen"))
        result["dagger"] = dag["iterations"][-1]
    return result


def train_seeds(profile: str, config_path: str | Path, seeds=None, resume: bool = True, workers: int = 2,
                progress: bool = True) -> dict[int, dict]:
    """:func:`train_run` once per training seed (default: the profile's ``SIZES[...]["training_seeds"]``);
    returns seed -> its result."""
    seeds = training_seeds(profile) if seeds is None else seeds
    return {s: train_run(profile, config_path, resume, workers, progress, seed=s) for s in seeds}


def training_seeds(profile: str) -> tuple[int, ...]:
    return tuple(SIZES[profile]["training_seeds"])


def evaluate_seeds(profile: str, name: str, seeds=None, **kwargs) -> tuple[dict, list[Path]]:
    """:func:`evaluate_run` of planner ``name`` trained with each seed (default: the profile's);
    returns (:func:`~dgnav.eval.summary.summarise_seeds` of their summaries, their folders in seed order).
    With one seed the summary is that evaluation's own, with bootstrap CIs."""
    from dgnav.config import seed_run_name
    from dgnav.eval.summary import summarise_seeds

    seeds = training_seeds(profile) if seeds is None else seeds
    runs = [evaluate_run(profile, seed_run_name(name, s), **kwargs) for s in seeds]
    return summarise_seeds([summary for summary, _ in runs]), [folder for _, folder in runs]


def eval_tag(dataset: str, split: str, gamma, waypoints: str = "learned", shuffle: bool = False,
             max_episodes: int | None = None, seed: int = 0, teacher_shadow: bool = False,
             teacher_first: int = 0, teacher_mix: float = 0.0) -> str:
    """The folder name of an evaluation under eval/<name>/, e.g. R2R_CE_val_unseen_fixed0.5_learned;
    a calibrated rule carries a short hash of its config, so a recalibration gets new folders."""
    import hashlib

    plain = gamma.dispersion_mode == "linear" or gamma.strategy in ("fixed", "random")  # sigma not used
    mode = "" if plain else f"_{gamma.dispersion_mode}"
    fix = gamma.gamma_fix if gamma.strategy == "fixed" else ""
    calibrated = "" if gamma.strategy in ("fixed", "random") else \
        "_" + hashlib.sha256(json.dumps(dataclasses.asdict(gamma), sort_keys=True).encode()).hexdigest()[:6]
    return (f"{dataset}_{split}_{gamma.strategy}{fix}{mode}{calibrated}_{waypoints}{'_shuffled' if shuffle else ''}"
            f"{f'_n{max_episodes}' if max_episodes else ''}{f'_seed{seed}' if seed else ''}"
            f"{'_shadow' if teacher_shadow else ''}{f'_teacher_first{teacher_first}' if teacher_first else ''}"
            f"{f'_teacher_mix{teacher_mix:g}' if teacher_mix else ''}")


def sigma_stats_path(profile: str, dispersion_mode: str = "linear") -> Path:
    return RunPaths(profile).base / f"sigma_stats{'' if dispersion_mode == 'linear' else '_' + dispersion_mode}.json"


def load_sigma_stats(profile: str, dispersion_mode: str = "linear"):
    """The :class:`~dgnav.mapping.adaptive.SigmaStats` notebook 04 saved (``calibrate_sigma``)."""
    from dgnav.errors import DgnavError
    from dgnav.mapping.adaptive import SigmaStats

    path = sigma_stats_path(profile, dispersion_mode)
    if not path.exists():
        raise DgnavError(f"{path} is missing: run notebook 04 (calibrate_sigma) for profile {profile!r} first")
    return SigmaStats.from_json(path.read_text())


def _finished_history(out: Path, train_cfg, data: dict) -> dict | None:
    """The history of a finished planner run in ``out`` trained with ``train_cfg`` on ``data``
    (a Stage A fingerprint), else None."""
    path = out / "history.json"
    if not (out / "planner.pt").exists() or not path.exists():
        return None
    history = json.loads(path.read_text())
    same = history.get("config") == json.loads(json.dumps(json_safe(train_cfg.to_dict() | {"data": data})))
    return history if same and len(history.get("epochs", [])) == train_cfg.epochs else None


def evaluate_run(profile: str, name: str = "dgnav", policy: str = "planner", gamma=None, dataset: str = "R2R_CE",
                 split: str = "val_unseen", shuffle: bool = False, waypoints: str = "learned",
                 max_episodes: int | None = None, workers: int = 1, tag: str | None = None, seed: int = 0,
                 progress: bool = True, lockstep: int = 1, teacher_shadow: bool = False,
                 teacher_first: int = 0, teacher_mix: float = 0.0) -> tuple[dict, Path]:
    """Evaluate (or finish evaluating) one policy; returns (summary, its folder). ``lockstep``:
    episodes run at once per worker, the planner batched over them (:func:`~dgnav.eval.evaluate.evaluate`);
    ``teacher_shadow``: the records also hold the teacher's view of every step (:mod:`dgnav.eval.regret`);
    ``teacher_first`` / ``teacher_mix``: with it, the teacher's choice is executed at the first K
    decisions / at each decision with probability q (what-ifs)."""
    from dgnav.eval.evaluate import EvalConfig, evaluate_parallel
    from dgnav.mapping.adaptive import GammaConfig

    gamma = gamma or GammaConfig()
    paths = RunPaths(profile)
    config = EvalConfig(dataset=dataset, split=split, policy=policy, gamma=gamma, shuffle_instructions=shuffle,
                        max_episodes=max_episodes, seed=seed, teacher_shadow=teacher_shadow,
                        teacher_first=teacher_first, teacher_mix=teacher_mix)
    tag = tag or eval_tag(dataset, split, gamma, waypoints, shuffle, max_episodes, seed, teacher_shadow, teacher_first,
                          teacher_mix)
    out = paths.eval_dir(name if policy == "planner" else policy, tag)
    spec = ModelSpec(profile, policy, name, waypoints)
    summary = evaluate_parallel(paths.benchmark, out, config, spec, workers=workers, progress=progress,
                                fingerprint=spec.fingerprint(), lockstep=lockstep)
    write_json(out / "summary.json", json_safe(summary))
    return summary, out


def evaluate_many(profile: str, name: str, gammas: dict, dataset: str = "R2R_CE", split: str = "val_unseen",
                  max_episodes: int | None = None, workers: int = 1, progress: bool = True) -> dict[str, dict]:
    """:func:`evaluate_run` of planner ``name`` under each gamma config (a table's rows);
    returns row -> {"summary", "dir", "gammas" (every step's gamma_t)}."""
    from dgnav.eval.records import read_records

    out = {}
    for row, gamma in gammas.items():
        summary, folder = evaluate_run(profile, name, gamma=gamma, dataset=dataset, split=split,
                                       max_episodes=max_episodes, workers=workers, progress=progress)
        gammas_t = [g for r in read_records(folder / "records.jsonl") for g in r["gammas"] if g is not None]
        out[row] = {"summary": summary, "dir": folder, "gammas": gammas_t}
    return out


def trace_episode(profile: str, name: str = "dgnav", episode_id: str | None = None, gamma=None,
                  policy: str = "planner", dataset: str = "R2R_CE", split: str = "val_unseen",
                  max_episodes: int | None = None, snapshot_steps: int = 3, seed: int = 0) -> dict:
    """One episode, as :func:`evaluate_run` with the same ``max_episodes`` runs it (the same
    per-episode seed), with per-step graph snapshots (Figs. 8, 9); ``episode_id`` None takes the
    split's first episode."""
    from dgnav.data.store import Benchmark
    from dgnav.eval.evaluate import EvalConfig
    from dgnav.eval.trace import trace_episode as trace
    from dgnav.mapping.adaptive import GammaConfig

    paths = RunPaths(profile)
    if episode_id is None:
        episode_id = str(Benchmark(paths.benchmark).episodes(dataset, split)[0].episode_id)
    config = EvalConfig(dataset=dataset, split=split, policy=policy, gamma=gamma or GammaConfig(), seed=seed,
                        max_episodes=max_episodes)
    return trace(paths.benchmark, config, ModelSpec(profile, policy, name)(), episode_id, snapshot_steps)


def agreement_run(profile: str, name: str = "dgnav", dataset: str = "R2R_CE", shuffle_seed: int = 0,
                  progress: bool = True) -> dict[str, dict]:
    """Teacher agreement of planner ``name`` on the Stage A val_seen rollouts
    (:func:`~dgnav.eval.agreement.teacher_agreement`), with the true words and with the words
    shuffled across rollouts, the first-turn rule's first steps
    (:func:`~dgnav.eval.agreement.turn_rule_agreement`) and the first turn made again at the second
    decision (:func:`~dgnav.eval.agreement.turn_repeat_rate`, true and shuffled words); returns
    {"true", "shuffled", "rule", "repeat", "repeat_shuffled"}."""
    from dgnav.eval.agreement import teacher_agreement, turn_repeat_rate, turn_rule_agreement, with_shuffled_words
    from dgnav.train.planner import load_planner

    paths = RunPaths(profile)
    planner = load_planner(paths.planner(name))
    _, val = stage_a_samples(paths, dataset, progress=progress, text_layer=planner.config.text_layer)
    shuffled = with_shuffled_words(val, shuffle_seed)
    return {"true": teacher_agreement(planner, val), "shuffled": teacher_agreement(planner, shuffled),
            "rule": turn_rule_agreement(val), "repeat": turn_repeat_rate(planner, val),
            "repeat_shuffled": turn_repeat_rate(planner, shuffled)}


def calibrate_sigma(profile: str, name: str = "baseline", dataset: str = "R2R_CE", dispersion_mode: str = "linear",
                    max_quantile: float = 0.99, workers: int = 1, progress: bool = True):
    """Evaluate the fixed-gamma run ``name`` on val_seen, fit :class:`SigmaStats` to every step's
    sigma_t (DESIGN.md 2.3), save it as ``runs/<profile>/sigma_stats[_<mode>].json``; returns
    (stats, sigmas)."""
    import math

    from dgnav.eval.records import read_records
    from dgnav.io import atomic_write_bytes
    from dgnav.mapping.adaptive import GammaConfig, calibrate

    gamma = GammaConfig(dispersion_mode=dispersion_mode)
    _, out = evaluate_run(profile, name, "planner", gamma, dataset, "val_seen", workers=workers, progress=progress,
                          tag=f"{dataset}_val_seen_calibration_{dispersion_mode}")
    sigmas = [s for r in read_records(out / "records.jsonl") for s in r["sigmas"]
              if s is not None and math.isfinite(s)]
    stats = calibrate(sigmas, max_quantile=max_quantile, dispersion_mode=dispersion_mode)
    atomic_write_bytes(sigma_stats_path(profile, dispersion_mode), stats.to_json().encode())
    return stats, sigmas
