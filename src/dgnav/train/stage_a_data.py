"""Stage A's data for a run folder (docs/design.md 2.4b): which teacher rollouts a profile records, what
they depend on, and the training and validation samples built from them, with paraphrases,
sub-instruction targets, relabelled goals and augmented paths (:mod:`dgnav.train.offline` records
the rollouts; :mod:`dgnav.run_paths` says where they live)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from dgnav.data.store import PLANNING_STEPS, TEACHERS
from dgnav.errors import ConfigError, DatasetError
from dgnav.profiles import get_profile
from dgnav.run_paths import RunPaths
from dgnav.train.run_models import instruction_encoder, words_lookup


def stage_a_configs(profile: str, dataset: str = "R2R_CE", seed: int = 0) -> dict:
    """The Stage A collections of a profile: split -> CollectConfig (train and val_seen)."""
    from dgnav.train.offline import CollectConfig

    size = get_profile(profile)
    return {split: CollectConfig(dataset=dataset, split=split, rollouts_per_path=rollouts, max_paths=cap,
                                 max_planning_steps=PLANNING_STEPS[dataset], teacher=TEACHERS[dataset], seed=seed)
            for split, rollouts, cap in (("train", size.rollouts_per_path, size.max_paths),
                                         ("val_seen", 1, size.val_paths))}


def stage_a_fingerprint(paths: RunPaths, dataset: str = "R2R_CE", seed: int = 0, augment_paths: int = 0) -> dict:
    """split -> sha256 of what its collection depends on (config, episodes, checkpoints,
    controller), so a planner trained on other data is never taken for a finished run. With
    ``augment_paths`` also "train_aug<n>": the train collection's dependencies and the augmented
    paths' config (the paths are made from the benchmark by that config, so this is known before
    they are)."""
    import hashlib
    from dataclasses import asdict

    from dgnav.io import dumps_json
    from dgnav.train.offline import collection_meta

    def sha(meta: dict) -> str:
        return hashlib.sha256(dumps_json(meta).encode()).hexdigest()

    configs = stage_a_configs(paths.profile, dataset, seed)
    metas = {split: collection_meta(cfg, paths.benchmark, paths.predictor, paths.view_encoder)
             for split, cfg in configs.items()}
    out = {split: sha(meta) for split, meta in metas.items()}
    if augment_paths:
        augment = augment_paths_config(configs["train"], augment_paths)
        out[f"train_aug{augment_paths}"] = sha(metas["train"] | {"augment_paths": asdict(augment)})
    return out


def stage_a_samples(paths: RunPaths, dataset: str = "R2R_CE", workers: int = 2, seed: int = 0, progress: bool = True,
                    text_layer: int = 0, paraphrases: int = 0, sub_instructions: bool = False,
                    relabel_share: float = 0.0, relabel_goals_per_step: int = 1, augment_paths: int = 0, device="cpu"):
    """Collect (or reuse) the teacher rollouts of train and val_seen; returns StepSamples for both,
    with word features from MiniLM's hidden state ``text_layer``. A train rollout draws one of its
    path's instructions and ``paraphrases`` generated ones (:mod:`dgnav.data.augment`) per epoch;
    a val_seen rollout is paired with each of its path's instructions. ``sub_instructions`` gives the
    train samples the targets of the sub-instruction pointer: the paraphrases' sub-instructions and
    each step's progress along its reference path. ``relabel_share`` adds that share of the train
    steps relabelled for other goals (:func:`~dgnav.train.relabel.relabel_goals`,
    ``relabel_goals_per_step`` new goals per recorded step, cached beside the rollouts) as one-step
    rollouts, batched in packs (:func:`~dgnav.train.relabel_units.with_relabelled`).
    ``augment_paths`` adds that many augmented paths per train house (:mod:`dgnav.data.augment_paths`),
    recorded as the train paths are, to the train rollouts. Instructions not in the cache yet are
    encoded on ``device``; the rollouts are recorded by CPU worker processes, and the samples hand
    out their batches on the CPU until moved (:meth:`~dgnav.train.step_samples.StepSamples.to`)."""
    from dgnav.data.store import Benchmark
    from dgnav.train.offline import collect_rollouts, load_rollouts, one_per_instruction
    from dgnav.train.step_samples import StepSamples

    if sub_instructions and not paraphrases:
        raise ConfigError("the sub-instruction pointer needs paraphrases > 0 (only generated instructions "
                          "come with their sub-instructions)")
    out = {}
    configs = stage_a_configs(paths.profile, dataset, seed)
    for split, cfg in configs.items():
        shards = collect_rollouts(paths.benchmark, paths.rollouts(dataset, split, seed), paths.predictor,
                                  paths.view_encoder, cfg, workers=workers, progress=progress)
        out[split] = load_rollouts(shards)
    out["val_seen"] = one_per_instruction(out["val_seen"])
    bench = Benchmark(paths.benchmark)
    train_episodes = bench.episodes(dataset, "train")
    folder = paths.rollouts(dataset, "train", seed)
    collections = [(out["train"], folder)]  # (rollouts, folder) per collection, each relabelled into its folder
    if augment_paths:
        extra, rollouts, aug_folder = augmented_rollouts(paths, dataset, configs["train"], augment_paths, workers,
                                                         progress)
        collections.append((rollouts, aug_folder))
        out["train"] = out["train"] + rollouts
        train_episodes += extra
    generated = {}
    if paraphrases:
        from dgnav.data.augment import generated_paraphrases

        wanted = {r["episode_id"] for r in out["train"]}
        generated = generated_paraphrases(bench, dataset, [e for e in train_episodes if str(e.episode_id) in wanted],
                                          paraphrases, seed)
    alternatives = {eid: [g.text for g in gs] for eid, gs in generated.items()}
    subs = sub_instruction_targets(folder, bench, dataset, out["train"], generated, text_layer, train_episodes) \
        if sub_instructions else None
    train, units = out["train"], None
    if relabel_share > 0:
        from dgnav.train.relabel import RelabelConfig, relabel_collections
        from dgnav.train.relabel_units import with_relabelled

        made = relabel_collections(paths.benchmark, dataset, [
            (rollouts, where / f"relabel_g{relabel_goals_per_step}", where / "collection.json")
            for rollouts, where in collections], RelabelConfig(goals_per_step=relabel_goals_per_step, seed=seed),
            workers, progress, train_episodes)
        steps = []
        offset = 0  # each collection's steps point at its rollouts' place in the train list
        for (rollouts, _), mine in zip(collections, made):
            steps += [replace(s, rollout=s.rollout + offset) for s in mine]
            offset += len(rollouts)
        train, units = with_relabelled(train, steps, [relabel_share] * len(steps), seed)
        if sub_instructions:
            encoder = instruction_encoder(text_layer)
            subs |= sub_instruction_spans(encoder, {s.text: s.subs for s in steps if s.text not in subs})
    texts = {t for rs in (train, out["val_seen"]) for r in rs for t in r["instructions"]}
    texts |= {t for v in alternatives.values() for t in v}
    texts = sorted(texts)
    words = dict(zip(texts, words_lookup(paths, text_layer, device)(texts)))
    return (StepSamples(train, words, alternatives, subs, units=units), StepSamples(out["val_seen"], words))


def augment_paths_config(train_config, per_scene: int):
    """The augmented paths of a train collection: ``per_scene`` per train house, drawn with its seed."""
    from dgnav.data.augment_paths import AugmentPathsConfig

    return AugmentPathsConfig(paths_per_scene=per_scene, seed=train_config.seed)


def augmented_rollouts(paths: RunPaths, dataset: str, train_config, per_scene: int, workers: int = 2,
                       progress: bool = True):
    """(episodes, rollouts, folder) of ``per_scene`` augmented paths per train house
    (:mod:`dgnav.data.augment_paths`), collected as ``train_config`` collects the train split, in
    ``rollouts/<dataset>/seed<k>/train_aug<per_scene>``."""
    from dgnav.data.augment_paths import augmented_paths
    from dgnav.train.offline import collect_rollouts, load_rollouts

    folder = paths.rollouts(dataset, f"train_aug{per_scene}", train_config.seed)
    episodes_file = folder / "episodes.json.gz"
    episodes = augmented_paths(paths.benchmark, dataset, episodes_file, augment_paths_config(train_config, per_scene),
                               workers, progress)
    shards = collect_rollouts(paths.benchmark, folder, paths.predictor, paths.view_encoder,
                              replace(train_config, episodes_file=str(episodes_file)), workers=workers,
                              progress=progress)
    return episodes, load_rollouts(shards), folder


def sub_instruction_targets(folder: Path, bench, dataset: str, train: list[dict], generated: dict,
                             text_layer: int, episodes=None) -> dict[str, np.ndarray]:
    """text -> (K, 3) [word-piece start, end, at_m] of each generated instruction's sub-instructions;
    sets each train rollout's ``progress_m`` (per record, along its reference path; the episodes are
    ``episodes``, default the benchmark's train split)."""
    for r in train:
        if any(rec.position_xy is None for rec in r["records"]):
            raise DatasetError(f"{folder}: rollouts recorded without the agent's "
                               f"positions (episode {r['episode_id']}); delete the folder to collect them again")
    attach_progress(train, bench.episodes(dataset, "train") if episodes is None else episodes)
    encoder = instruction_encoder(text_layer)
    return sub_instruction_spans(encoder, {g.text: [(s.start, s.end, s.at_m) for s in g.sub_instructions]
                                           for gs in generated.values() for g in gs})


def attach_progress(rollouts: list[dict], episodes) -> None:
    """Sets each rollout's ``progress_m``: per record, metres along its episode's reference path
    (``episodes`` hold the rollouts' episodes; records need ``position_xy``)."""
    from dgnav.data.sub_instructions import along_path_m

    reference = {str(e.episode_id): e.reference_path_xy for e in episodes}
    for r in rollouts:
        r["progress_m"] = [along_path_m(reference[r["episode_id"]], rec.position_xy) for rec in r["records"]]


def sub_instruction_spans(encoder, subs: dict) -> dict[str, np.ndarray]:
    """text -> (K, 3) [word-piece start, end, at_m] of its sub-instructions, for ``subs``: text -> its
    sub-instructions (char start, end, at_m); the texts are tokenized in batches."""
    texts = list(subs)
    spans = encoder.token_spans_many(texts, [[(a, b) for a, b, _ in subs[t]] for t in texts])
    return {t: np.concatenate([sp, [[at] for _, _, at in subs[t]]], axis=1) for t, sp in zip(texts, spans)}
