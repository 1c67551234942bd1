"""Stage A data (docs/design.md 2.4b): teacher rollouts recorded once with cached features.

Rollouts are recorded per *path* (the episodes sharing a ``trajectory_id``): the teacher
heads for the path's goal whatever the instruction says, so the three R2R instructions of a
path would give three copies of one rollout. For each path, ``rollouts_per_path`` rollouts of
the map agent driven by a :class:`~dgnav.agent.policies.RecordingTeacher` (learned waypoints,
gamma fixed at gamma_fix, random deviations with probability ``deviation_p`` from the second
rollout on) store per step the planner's :class:`~dgnav.model.batch.StepRecord` with the
teacher's label, per rollout the frozen view features of every visited panorama and the path's
instructions (``instructions``, ``episode_ids``): training draws one of them per epoch,
validation pairs the rollout with each (:func:`one_per_instruction`).

Paths are processed in shards of ``shard_size``; each shard is one file
``shard_00000.pt`` written atomically, so a killed collection resumes at the first missing
shard and never mixes half-written data.
"""

from __future__ import annotations

import io
import json
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm.auto import tqdm

from dgnav.agent.controller import ControllerConfig
from dgnav.agent.map_agent import MapAgentConfig, run_episode
from dgnav.agent.policies import RecordingTeacher
from dgnav.agent.teacher import make_teacher
from dgnav.data.episode import episodes_by_path, load_episodes
from dgnav.data.store import Benchmark
from dgnav.errors import ConfigError, DatasetError
from dgnav.io import atomic_write_bytes, sha256_file, write_json
from dgnav.mapping.adaptive import GammaConfig
from dgnav.model.batch import StepRecord
from dgnav.sim.env import NavEnv
from dgnav.validation import differing_keys


@dataclass(frozen=True)
class CollectConfig:
    dataset: str = "R2R_CE"
    split: str = "train"
    rollouts_per_path: int = 1
    deviation_p: float = 0.2
    max_planning_steps: int = 15
    gamma_fix: float = 0.5
    shard_size: int = 40  # paths per shard
    max_paths: int | None = None
    teacher: str = "spl"  # "spl" (R2R) or "ndtw" (RxR: follow the reference path)
    seed: int = 0
    # episodes from this file instead of the benchmark's split (augmented paths, dgnav.data.augment_paths);
    # its scenes are the benchmark's. Left out of the collection's fingerprint while None
    episodes_file: str | None = None

    def __post_init__(self):
        if self.rollouts_per_path < 1 or self.shard_size < 1:
            raise ConfigError("CollectConfig needs rollouts_per_path >= 1 and shard_size >= 1")
        if self.max_paths is not None and self.max_paths < 1:
            raise ConfigError(f"CollectConfig.max_paths must be >= 1 or None, got {self.max_paths}")
        if not 0 <= self.deviation_p <= 1:
            raise ConfigError(f"CollectConfig.deviation_p must be in [0, 1], got {self.deviation_p}")
        if self.teacher not in ("spl", "ndtw"):
            raise ConfigError(f"CollectConfig.teacher must be 'spl' or 'ndtw', got {self.teacher!r}")
        if self.episodes_file is not None and self.teacher != "spl":
            raise ConfigError("CollectConfig.episodes_file needs teacher 'spl' (the file has no ground truth)")

    def to_dict(self) -> dict:
        d = asdict(self)
        if d["episodes_file"] is None:
            del d["episodes_file"]
        return d

    def episodes(self, bench: Benchmark) -> list:
        """The episodes to roll out: the benchmark split's, or those of :attr:`episodes_file`."""
        if self.episodes_file is None:
            return bench.episodes(self.dataset, self.split)
        episodes = load_episodes(self.episodes_file)
        known = set(bench.scene_ids("train"))
        for e in episodes:
            if e.scene_id not in known:
                raise DatasetError(f"{self.episodes_file}: episode {e.episode_id}: scene_id {e.scene_id!r} is not "
                                   f"a train house of the benchmark {bench.root}")
        return episodes

    def episode_files(self, bench: Benchmark) -> list[Path]:
        if self.episodes_file is not None:
            return [Path(self.episodes_file)]
        return [bench.split_path(self.dataset, self.split), bench.gt_path(self.dataset, self.split)]


PANORAMA_MEMO = 64  # panoramas (rendered and encoded) a shard keeps: a path's rollouts follow each other


def _collect_shard(args) -> bytes:
    root, paths, shard, cfg, waypoints_path, view_encoder_path = args  # paths: trajectory ids
    from dgnav.mapping.waypoints import load_predictor
    from dgnav.model.view_encoder import EncodeMemo, load_view_encoder

    torch.set_num_threads(1)
    bench = Benchmark(root)
    by_path = episodes_by_path(cfg.episodes(bench))
    groups = [by_path[t] for t in paths]
    episodes = [g[0] for g in groups]  # the rollouts start and end where every episode of the path does
    predictor, encoder = load_predictor(waypoints_path), EncodeMemo(load_view_encoder(view_encoder_path), PANORAMA_MEMO)
    agent = MapAgentConfig(max_planning_steps=cfg.max_planning_steps, gamma=GammaConfig(gamma_fix=cfg.gamma_fix))
    env = NavEnv(bench.scenes(sorted({e.scene_id for e in episodes})), panorama_cache=PANORAMA_MEMO)
    gt = bench.gt_locations(cfg.dataset, cfg.split) if cfg.teacher == "ndtw" else {}
    rollouts = []
    try:
        for k, (e, group) in enumerate(zip(episodes, groups)):
            for r in range(cfg.rollouts_per_path):
                rng = np.random.default_rng([cfg.seed, shard, k, r])
                # the environment's navmesh (the same agent radius as the benchmark's): one navmesh
                # and one goal field per house and episode instead of two
                teacher = make_teacher(cfg.teacher, env.navmesh(e.scene_id), e, gt.get(str(e.episode_id)))
                policy = RecordingTeacher(teacher, encoder, cfg.deviation_p if r else 0.0, rng)
                run_episode(env, e, predictor, policy, agent, rng)
                rollouts.append({"episode_id": str(e.episode_id), "trajectory_id": str(e.trajectory_id),
                                 "rollout": r, "episode_ids": [str(g.episode_id) for g in group],
                                 "instructions": [g.instruction.instruction_text for g in group],
                                 "views": policy.stacked(),
                                 "records": [rec.to_dict() for rec in policy.records]})
    finally:
        env.close()
    buf = io.BytesIO()
    torch.save({"config": cfg.to_dict(), "rollouts": rollouts}, buf)
    return buf.getvalue()


def one_per_instruction(rollouts: list[dict]) -> list[dict]:
    """Each rollout once per instruction of its path (shallow copies: records and views shared),
    as the episodes themselves would have been recorded; for validation."""
    return [{**r, "episode_id": eid, "episode_ids": [eid], "instructions": [text]}
            for r in rollouts for eid, text in zip(r["episode_ids"], r["instructions"])]


def collection_meta(config: CollectConfig, bench_root, waypoints_path, view_encoder_path) -> dict:
    """What a collection depends on: its config, the split's episode files and the checkpoints
    (sha256 of their contents, not paths) and the controller's settings. Kept as
    ``collection.json`` beside the shards."""
    files = config.episode_files(Benchmark(bench_root))
    return {"config": config.to_dict(), "episodes": {f.name: sha256_file(f) for f in files if f.exists()},
            "waypoints": sha256_file(waypoints_path), "view_encoder": sha256_file(view_encoder_path),
            "controller": asdict(ControllerConfig())}


def collect_rollouts(bench_root, out_dir, waypoints_path, view_encoder_path, config: CollectConfig | None = None,
                     workers: int = 1, progress: bool = True) -> list[Path]:
    """Write (or complete) the shards of a collection; returns their paths.

    The first rollout of each path follows the teacher exactly; the others deviate."""
    cfg = config or CollectConfig()
    out_dir = Path(out_dir)
    meta = collection_meta(cfg, bench_root, waypoints_path, view_encoder_path)
    meta_path = out_dir / "collection.json"
    held = json.loads(meta_path.read_text()) if meta_path.exists() else meta
    if held != meta:
        raise ConfigError(f"{meta_path}: these shards were collected with another config, other episodes or "
                          f"other model checkpoints (differs at {', '.join(differing_keys(held, meta))}); delete "
                          f"the folder to collect again")
    write_json(meta_path, meta)
    bench = Benchmark(bench_root)
    ids = list(episodes_by_path(cfg.episodes(bench)))[:cfg.max_paths]
    if not ids:
        raise DatasetError(f"{cfg.episode_files(bench)[0]}: no episodes")
    shards = [ids[i:i + cfg.shard_size] for i in range(0, len(ids), cfg.shard_size)]
    paths = [out_dir / f"shard_{k:05d}.pt" for k in range(len(shards))]
    todo = [(str(bench.root), shard, k, cfg, str(waypoints_path), str(view_encoder_path))
            for k, (shard, path) in enumerate(zip(shards, paths)) if not path.exists()]
    with tqdm(total=len(shards), initial=len(shards) - len(todo), desc=f"teacher rollouts [{cfg.split}]",
              disable=not progress) as bar:
        if workers > 1 and len(todo) > 1:
            import multiprocessing as mp

            # spawn: forking after torch / gloo threads started can deadlock
            with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn")) as pool:
                for job, data in zip(todo, pool.map(_collect_shard, todo)):
                    atomic_write_bytes(paths[job[2]], data)
                    bar.update()
        else:
            for job in todo:
                atomic_write_bytes(paths[job[2]], _collect_shard(job))
                bar.update()
    return paths


def load_rollouts(paths) -> list[dict]:
    """All rollouts of the shards, records as :class:`StepRecord`, views float32."""
    out = []
    for p in paths:
        p = Path(p)
        if not p.exists():
            raise DatasetError(f"{p}: missing rollout shard (run the collection again to complete it)")
        data = torch.load(io.BytesIO(p.read_bytes()), weights_only=False)
        for r in data["rollouts"]:
            r["records"] = [StepRecord.from_dict(d) for d in r["records"]]
            r["views"] = np.asarray(r["views"], np.float32)
            out.append(r)
    return out
