"""Evaluation stages: a policy on a split under a gamma strategy (resumable records), per gamma
row or training seed, one traced episode, teacher agreement on val_seen, and sigma calibration."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

from dgnav.io import json_safe, write_json
from dgnav.run_paths import RunPaths
from dgnav.stages.training import training_seeds
from dgnav.train.run_models import ModelSpec
from dgnav.train.stage_a_data import stage_a_samples


def evaluate_seeds(profile: str, name: str, seeds=None, **kwargs) -> tuple[dict, list[Path]]:
    """:func:`evaluate_run` of planner ``name`` trained with each seed (default: the profile's);
    returns (:func:`~dgnav.eval.summary.summarise_seeds` of their summaries, their folders in seed order).
    With one seed the summary is that evaluation's own, with bootstrap CIs."""
    from dgnav.config import seed_run_name
    from dgnav.eval.summary import summarise_seeds

    seeds = training_seeds(profile) if seeds is None else seeds
    runs = [evaluate_run(profile, seed_run_name(name, s), **kwargs) for s in seeds]
    return summarise_seeds([summary for summary, _ in runs]), [folder for _, folder in runs]


def power_note_of(reference, others, metric: str = "SR") -> str:
    """A table's power note (:func:`~dgnav.eval.summary.power_note`) from evaluation folders: each
    of ``others`` compared, paired on its episodes, with the ``reference`` row's folder. A row may
    be one folder or, for a trained model, its folders by training seed (:func:`evaluate_seeds`):
    the first seed's is compared."""
    from dgnav.eval.records import read_records
    from dgnav.eval.summary import compare_runs, power_note

    def first(row) -> Path:
        return Path(row) if isinstance(row, (str, Path)) else Path(row[0])

    base_dir = first(reference)
    base = read_records(base_dir / "records.jsonl")
    return power_note([compare_runs(base, read_records(first(f) / "records.jsonl"), metrics=(metric,))
                       for f in others if first(f) != base_dir], metric)


def paired_note(reference: tuple[str, list[Path]], others: dict[str, list[Path]], seeds) -> str:
    """A table's note on each trained row against the ``reference`` row, paired over paths within each
    training seed (:func:`~dgnav.eval.summary.compare_runs`) and, with several seeds, over their mean
    (:func:`~dgnav.eval.summary.compare_seed_means`): ``reference`` is (label, folders by seed),
    ``others`` label -> folders by seed, as :func:`evaluate_seeds` returns them."""
    from dgnav.eval.records import read_records
    from dgnav.eval.summary import compare_runs, compare_seed_means

    def interval(sr: dict) -> str:
        return f"{sr['diff']:+.2f} [{sr['low']:+.2f}, {sr['high']:+.2f}], p {sr['p_value']:.4f}"

    ref_label, ref_folders = reference
    ref_runs = [read_records(Path(d) / "records.jsonl") for d in ref_folders]
    parts = []
    for label, folders in others.items():
        runs = [read_records(Path(d) / "records.jsonl") for d in folders]
        for seed, ref_records, records in zip(seeds, ref_runs, runs):
            pair = compare_runs(ref_records, records)
            unpaired = pair["only_a"] + pair["only_b"]
            parts.append(f"{label} {interval(pair['SR'])}"
                         + (f" (seed {seed})" if len(seeds) > 1 else "")
                         + (f" (on the {pair['episodes']} episodes both hold; {unpaired} of one run only left out)"
                            if unpaired else ""))
        if len(seeds) > 1:
            pooled = compare_seed_means(ref_runs[:len(seeds)], runs[:len(seeds)])
            parts.append(f"{label} {interval(pooled['SR'])} (mean of the {len(seeds)} seeds)")
    seed_words = (f"training seed {seeds[0]}" if len(seeds) == 1 else
                  "each training seed, then each episode's SR averaged over the seeds")
    return (f"SR minus {ref_label}, paired over paths ({seed_words}; bootstrap 95 % and sign-flip p): "
            + "; ".join(parts) + ".")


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
        raise DgnavError(f"{path} is missing: run notebook 04 or `dgnav calibrate --profile {profile}` first")
    return SigmaStats.from_json(path.read_text())


def evaluate_run(profile: str, name: str = "dgnav", policy: str = "planner", gamma=None, dataset: str = "R2R_CE",
                 split: str = "val_unseen", shuffle: bool = False, waypoints: str = "learned",
                 max_episodes: int | None = None, workers: int = 1, tag: str | None = None, seed: int = 0,
                 progress: bool = True, lockstep: int = 1, teacher_shadow: bool = False,
                 teacher_first: int = 0, teacher_mix: float = 0.0, device="auto",
                 precision: str = "fp32") -> tuple[dict, Path]:
    """Evaluate (or finish evaluating) one policy; returns (summary, its folder). ``lockstep``:
    episodes run at once per worker, the planner batched over them (:func:`~dgnav.eval.evaluate.evaluate`);
    ``teacher_shadow``: the records also hold the teacher's view of every step (:mod:`dgnav.eval.regret`);
    ``teacher_first`` / ``teacher_mix``: with it, the teacher's choice is executed at the first K
    decisions / at each decision with probability q (what-ifs).
    ``device`` (a :mod:`dgnav.devices` setting) holds the models of every worker process, which render
    on the CPU; ``precision`` "bf16" runs the planner under autocast (CUDA only). Neither is part of
    the evaluation's claim (its records match to float rounding, as with ``lockstep``)."""
    from dgnav.devices import check_precision, resolve_device
    from dgnav.eval.evaluate import EvalConfig, evaluate_parallel
    from dgnav.mapping.adaptive import GammaConfig

    device = resolve_device(device)  # here, so a missing GPU is reported before any worker starts
    precision = check_precision(precision, device)

    gamma = gamma or GammaConfig()
    paths = RunPaths(profile)
    config = EvalConfig(dataset=dataset, split=split, policy=policy, gamma=gamma, shuffle_instructions=shuffle,
                        max_episodes=max_episodes, seed=seed, teacher_shadow=teacher_shadow,
                        teacher_first=teacher_first, teacher_mix=teacher_mix)
    tag = tag or eval_tag(dataset, split, gamma, waypoints, shuffle, max_episodes, seed, teacher_shadow, teacher_first,
                          teacher_mix)
    out = paths.eval_dir(name if policy == "planner" else policy, tag)
    spec = ModelSpec(profile, policy, name, waypoints, device=str(device), precision=precision)
    summary = evaluate_parallel(paths.benchmark, out, config, spec, workers=workers, progress=progress,
                                fingerprint=spec.fingerprint(), lockstep=lockstep)
    write_json(out / "summary.json", json_safe(summary))
    write_leaderboard(out)
    return summary, out


def write_leaderboard(folder: Path) -> Path:
    """``<folder>/leaderboard.json`` from its ``records.jsonl``: VLN-CE's leaderboard file (``episodes``:
    episode id -> the agent's positions in Habitat's frame, :func:`~dgnav.eval.summary.leaderboard`) with
    the means of VLN-CE's metric keys (``metrics``: distance_to_goal, success, spl, ndtw, sdtw,
    path_length, oracle_success; rates as fractions)."""
    from dgnav.eval.metrics import VLNCE_KEYS, vlnce_metrics
    from dgnav.eval.records import read_records
    from dgnav.eval.summary import leaderboard

    records = read_records(Path(folder) / "records.jsonl")
    per_episode = [vlnce_metrics(r["metrics"]) for r in records]
    means = {k: float(sum(m[k] for m in per_episode) / len(per_episode)) if per_episode else float("nan")
             for k in VLNCE_KEYS.values()}
    path = Path(folder) / "leaderboard.json"
    write_json(path, json_safe({"metrics": means, "episodes": leaderboard(records)}))
    return path


def evaluate_many(profile: str, name: str, gammas: dict, dataset: str = "R2R_CE", split: str = "val_unseen",
                  max_episodes: int | None = None, workers: int = 1, progress: bool = True,
                  seeds=None) -> dict[str, dict]:
    """:func:`evaluate_seeds` of planner ``name`` under each gamma config (a table's rows), at each
    training seed (default: the profile's); returns row -> {"summary" (over the seeds), "dirs" (one
    folder per seed, in seed order), "gammas" (every step's gamma_t, all seeds)}."""
    from dgnav.eval.records import read_records

    out = {}
    for row, gamma in gammas.items():
        summary, folders = evaluate_seeds(profile, name, seeds, gamma=gamma, dataset=dataset, split=split,
                                          max_episodes=max_episodes, workers=workers, progress=progress)
        gammas_t = [g for folder in folders for r in read_records(folder / "records.jsonl")
                    for g in r["gammas"] if g is not None]
        out[row] = {"summary": summary, "dirs": folders, "gammas": gammas_t}
    return out


def trace_episode(profile: str, name: str = "dgnav", episode_id: str | None = None, gamma=None,
                  policy: str = "planner", dataset: str = "R2R_CE", split: str = "val_unseen",
                  max_episodes: int | None = None, snapshot_steps: int = 3, seed: int = 0, device="auto") -> dict:
    """One episode, as :func:`evaluate_run` with the same ``max_episodes`` runs it (the same
    per-episode seed), with per-step graph snapshots (Figs. 8, 9); ``episode_id`` None takes the
    split's first episode. The models run on ``device`` (a :mod:`dgnav.devices` setting)."""
    from dgnav.data.store import Benchmark
    from dgnav.devices import resolve_device
    from dgnav.eval.evaluate import EvalConfig
    from dgnav.eval.trace import trace_episode as trace
    from dgnav.mapping.adaptive import GammaConfig

    paths = RunPaths(profile)
    device = resolve_device(device)  # here, so a missing GPU is reported before any file is read
    if episode_id is None:
        episode_id = str(Benchmark(paths.benchmark).episodes(dataset, split)[0].episode_id)
    config = EvalConfig(dataset=dataset, split=split, policy=policy, gamma=gamma or GammaConfig(), seed=seed,
                        max_episodes=max_episodes)
    return trace(paths.benchmark, config, ModelSpec(profile, policy, name, device=str(device))(), episode_id,
                 snapshot_steps)


def agreement_run(profile: str, name: str = "dgnav", dataset: str = "R2R_CE", shuffle_seed: int = 0,
                  progress: bool = True, device="auto") -> dict[str, dict]:
    """Teacher agreement of planner ``name`` on the Stage A val_seen rollouts
    (:func:`~dgnav.eval.agreement.teacher_agreement`), with the true words and with the words
    shuffled across rollouts, the first-turn rule's first steps
    (:func:`~dgnav.eval.agreement.turn_rule_agreement`) and the first turn made again at the second
    decision (:func:`~dgnav.eval.agreement.turn_repeat_rate`, true and shuffled words); returns
    {"true", "shuffled", "rule", "repeat", "repeat_shuffled"}. The planner and its batches are on
    ``device`` (a :mod:`dgnav.devices` setting)."""
    from dgnav.devices import resolve_device
    from dgnav.eval.agreement import teacher_agreement, turn_repeat_rate, turn_rule_agreement, with_shuffled_words
    from dgnav.model.policy import load_planner

    paths = RunPaths(profile)
    device = resolve_device(device)
    planner = load_planner(paths.planner(name), device)
    _, val = stage_a_samples(paths, dataset, progress=progress, text_layer=planner.config.text_layer, device=device)
    val.to(device)
    shuffled = with_shuffled_words(val, shuffle_seed)
    return {"true": teacher_agreement(planner, val), "shuffled": teacher_agreement(planner, shuffled),
            "rule": turn_rule_agreement(val), "repeat": turn_repeat_rate(planner, val),
            "repeat_shuffled": turn_repeat_rate(planner, shuffled)}


def calibrate_sigma(profile: str, name: str = "baseline", dataset: str = "R2R_CE", dispersion_mode: str = "linear",
                    max_quantile: float = 0.99, workers: int = 1, progress: bool = True):
    """Evaluate the fixed-gamma run ``name`` on val_seen, fit :class:`SigmaStats` to every step's
    sigma_t (docs/design.md 2.3), save it as ``runs/<profile>/sigma_stats[_<mode>].json``; returns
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


def differing_traces(profile: str, name: str, episode_ids, gammas: dict, tries: int = 12, **kwargs):
    """(episode id, label -> trace): the first of ``episode_ids`` (at most ``tries``) whose traces
    under the gamma configs ``gammas`` (label -> GammaConfig) build different maps in their first
    three steps (:func:`~dgnav.eval.trace.maps_differ`), e.g. Fig. 8's fixed vs dynamic gamma; the
    last one tried if none differ (say so beside the figure: the rules then agree)."""
    from dgnav.eval.trace import maps_differ

    tried = None
    for episode_id in list(episode_ids)[:tries]:
        traces = {label: trace_episode(profile, name, episode_id, gamma, **kwargs) for label, gamma in gammas.items()}
        tried = episode_id, traces
        first, *rest = traces.values()
        if any(maps_differ(first, t) for t in rest):
            break
    return tried


def node_gate_means(profile: str, names, seed: int = 0, rollouts: int = 64, device="auto") -> dict[str, float]:
    """Planner name -> the mean of its node gate sigmoid(MLP(V)) (:class:`~dgnav.model.graph_transformer.NodeGate`)
    over the graph tokens of the first ``rollouts`` Stage A val_seen rollouts, in eval mode, on
    ``device`` (a :mod:`dgnav.devices` setting); planners without a gate are left out. Every gate
    starts at sigmoid(-8) ~ 3.4e-4 (:func:`node_gate_values`)."""
    from dgnav.config import seed_run_name
    from dgnav.devices import resolve_device
    from dgnav.model.policy import load_planner

    paths = RunPaths(profile)
    device = resolve_device(device)
    _, val = stage_a_samples(paths, "R2R_CE", progress=False, device=device)
    val.to(device)
    out = {}
    for name in names:
        planner = load_planner(paths.planner(seed_run_name(name, seed)), device).eval()
        if planner.graph.gate is not None:
            values = node_gate_values(planner, val, rollouts)
            out[name] = float(values.mean()) if len(values) else 0.0
    return out


def node_gate_values(planner, val, rollouts: int = 64):
    """Every element of a gated ``planner``'s node gate sigmoid(MLP(V)) over the graph tokens (padding
    left out) of the first ``rollouts`` rollouts of Stage A samples ``val``, flat (tokens x D,), in
    eval mode, on the planner's device."""
    import torch

    from dgnav.model.planner_inputs import NODE_PAD

    values, n = [], min(rollouts, len(val.rollouts))
    with torch.no_grad():
        for start in range(0, n, 16):
            x, _ = val.rollout_batch(range(start, min(start + 16, n)))
            gate = planner.graph.gate.value(planner.input_tokens(x)[3])  # (B, N, D)
            values.append(gate[x.node_type != NODE_PAD].flatten())  # (real tokens x D,)
    return torch.cat(values) if values else torch.zeros(0)


def node_gate_note(means: dict[str, float], start: float = 1 / (1 + math.exp(8))) -> str:
    """Table VI's note on the node gate (:func:`node_gate_means`): each gated planner's mean gate, and
    whether it moved from its start (by more than a factor of 2 either way); a gate that did not move
    leaves V as it was, so its row measures training noise, not gating."""
    if not means:
        return ""
    moved = {n: m > 2 * start or m < start / 2 for n, m in means.items()}
    parts = [f"{n} {m:.2e}" + ("" if moved[n] else " (not moved: the row measures nothing of gating)")
             for n, m in means.items()]
    return (f"Node gate after training, mean sigmoid(MLP(V)) over the graph tokens of (up to) 64 val_seen rollouts "
            f"(it starts at {start:.2e}): " + "; ".join(parts) + ".")
