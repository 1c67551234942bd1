"""The evaluation runner: a policy x split x gamma strategy, one JSON line per episode.

Each finished episode is appended to ``records.jsonl`` (flushed and fsynced) with its id,
positions, chosen actions, every metric, the sigma / gamma / N_node history, steps and
collisions. A killed evaluation restarts after the last complete line (a torn last line is
cut off), so no episode is lost or repeated. Aggregates are computed from those records only
(:mod:`dgnav.eval.summary`), as VLN-CE means, with bootstrap 95 % intervals.

Policies: ``planner`` (a trained checkpoint), ``random`` (a random ghost each step) and
``teacher`` ("spl" for R2R, "ndtw" for RxR: an upper bound). ``shuffle_instructions`` gives
each episode the instruction of an episode on another path (a fixed permutation), the check
that the planner uses language at all. ``teacher_shadow`` adds the teacher's view of every
decision to each record (``"shadow"``: :mod:`dgnav.eval.regret`), for on-policy regret.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from dgnav.agent.controller import ControllerConfig
from dgnav.agent.map_agent import MapAgentConfig, run_episodes
from dgnav.agent.teacher import GeodesicTeacher, make_teacher
from dgnav.data.store import DATASETS, PLANNING_STEPS, TEACHERS, Benchmark
from dgnav.errors import ConfigError, DatasetError
from dgnav.eval.records import append_record, read_records, write_records
from dgnav.eval.regret import TeacherShadow
from dgnav.eval.shuffle import shuffled_across_paths
from dgnav.eval.summary import summarise_records
from dgnav.io import atomic_write_bytes, dumps_json, sha256_file
from dgnav.mapping.adaptive import GammaConfig
from dgnav.sim.env import NavEnv
from dgnav.validation import check_field_types, differing_keys

POLICIES = ("planner", "random", "teacher")


@dataclass(frozen=True)
class EvalConfig:
    dataset: str = "R2R_CE"
    split: str = "val_unseen"
    policy: str = "planner"
    gamma: GammaConfig = field(default_factory=GammaConfig)
    max_planning_steps: int | None = None  # default 15 (R2R) / 25 (RxR)
    shuffle_instructions: bool = False
    max_episodes: int | None = None  # an evenly spread subset (episode_subset)
    seed: int = 0
    teacher_shadow: bool = False  # note the teacher's choice and ghost distances at every step (eval.regret)
    teacher_first: int = 0  # with teacher_shadow: the teacher's choice is executed at the first K decisions
    teacher_mix: float = 0.0  # with teacher_shadow: ... and at each decision with this probability

    def __post_init__(self):
        check_field_types(self)
        if self.max_episodes is not None and self.max_episodes < 1:
            raise ConfigError(f"EvalConfig.max_episodes must be >= 1 (None: all), got {self.max_episodes}")
        if self.max_planning_steps is not None and self.max_planning_steps < 1:
            raise ConfigError(f"EvalConfig.max_planning_steps must be >= 1 (None: the dataset's), "
                              f"got {self.max_planning_steps}")
        if self.seed < 0:
            raise ConfigError(f"EvalConfig.seed must be >= 0, got {self.seed}")
        if self.policy not in POLICIES:
            raise ConfigError(f"EvalConfig.policy must be one of {POLICIES}, got {self.policy!r}")
        if self.dataset not in DATASETS:
            raise ConfigError(f"EvalConfig.dataset must be one of {DATASETS}, got {self.dataset!r}")
        if self.teacher_first < 0 or (self.teacher_first and not self.teacher_shadow):
            raise ConfigError(f"EvalConfig.teacher_first must be >= 0 and needs teacher_shadow=True, "
                              f"got {self.teacher_first}")
        if not 0 <= self.teacher_mix <= 1 or (self.teacher_mix and not self.teacher_shadow):
            raise ConfigError(f"EvalConfig.teacher_mix must be in [0, 1] and needs teacher_shadow=True, "
                              f"got {self.teacher_mix}")

    @property
    def planning_steps(self) -> int:
        return self.max_planning_steps or PLANNING_STEPS[self.dataset]

    def to_dict(self) -> dict:
        """The config as claimed in eval_config.json; ``teacher_shadow``, ``teacher_first`` and
        ``teacher_mix`` are left out while off, so evaluations claimed before they existed still match."""
        d = asdict(self)
        for key in ("teacher_shadow", "teacher_first", "teacher_mix"):
            if not d[key]:
                del d[key]
        return d


@dataclass
class Models:
    """What the policies need: ``waypoints_for(scene_id)`` -> a waypoint source, and for
    ``planner`` the view encoder, planner and ``words_of(texts) -> list of (L, D) arrays``."""

    waypoints_for: object
    view_encoder: object = None
    planner: object = None
    words_of: object = None


def episode_subset(episodes: list, max_episodes: int | None) -> list:
    """At most ``max_episodes`` episodes spread evenly over the split's order (so a subset
    still covers every scene), in that order; all of them when None."""
    if max_episodes is None or max_episodes >= len(episodes):
        return list(episodes)
    keep = np.unique(np.linspace(0, len(episodes) - 1, max(max_episodes, 1)).round().astype(int))
    return [episodes[i] for i in keep]


def _meta(bench_root, config: EvalConfig, fingerprint: dict | None, shard) -> dict:
    """What an evaluation folder records of its evaluation, as JSON reads it back: config, the
    split's episode file (sha256), model fingerprint (e.g. checkpoint sha256s), the controller's
    settings and the shard."""
    episodes = sha256_file(Benchmark(bench_root).split_path(config.dataset, config.split))
    return json.loads(dumps_json({"config": config.to_dict(), "episodes": episodes, "models": fingerprint or {},
                                  "controller": asdict(ControllerConfig()), "shard": list(shard) if shard else None}))


def _claim(out_dir: Path, meta: dict) -> None:
    """Record ``meta`` (:func:`_meta`) in ``out_dir``; refuse a folder that holds another
    evaluation, so stale records are never reused."""
    out_dir.mkdir(parents=True, exist_ok=True)
    meta_path = out_dir / "eval_config.json"
    held = json.loads(meta_path.read_text()) if meta_path.exists() else meta
    if held != meta:
        raise ConfigError(f"{meta_path}: this folder holds an evaluation with another config, other episodes, "
                          f"other model checkpoints or another sharding (differs at "
                          f"{', '.join(differing_keys(held, meta))}); use another folder (tag) or delete it")
    atomic_write_bytes(meta_path, json.dumps(meta, indent=1, sort_keys=True).encode())


def checked_episodes(bench: Benchmark, config: EvalConfig) -> tuple[list, dict[str, np.ndarray]]:
    """The episodes ``config`` evaluates and the split's ground-truth paths (str(episode_id) ->
    (K, 2)), checked before anything is written: each episode's scene a house of the split, its start
    and goal navigable and connected, its ground-truth path present; else a DatasetError naming
    the file and the episode."""
    episodes = episode_subset(bench.episodes(config.dataset, config.split), config.max_episodes)
    if not episodes:
        raise DatasetError(f"{bench.split_path(config.dataset, config.split)}: no episodes")
    bench.check_navigable(config.dataset, config.split, episodes)
    gt = bench.gt_locations(config.dataset, config.split)
    missing = [str(e.episode_id) for e in episodes if str(e.episode_id) not in gt]
    if missing:
        raise DatasetError(f"{bench.gt_path(config.dataset, config.split)}: no ground-truth path for "
                           f"{len(missing)} episode(s), e.g. {missing[:5]}")
    return episodes, gt


def in_episode_order(records: list[dict], episodes) -> list[dict]:
    """``records`` sorted into the order of ``episodes`` (lockstep appends them as episodes finish; the
    clustered bootstrap numbers clusters by first appearance, so its intervals depend on the order)."""
    order = {str(e.episode_id): k for k, e in enumerate(episodes)}
    return sorted(records, key=lambda rec: order[rec["episode_id"]])


def _finished(out_dir: Path, meta: dict, episodes) -> dict | None:
    """The summary of ``out_dir`` when it already holds the records of every one of ``episodes`` for
    the evaluation ``meta`` describes, whatever number of workers made them (the records are the
    same for any: the shard is not compared); else None."""
    meta_path = out_dir / "eval_config.json"
    if not meta_path.exists() or {**json.loads(meta_path.read_text()), "shard": None} != {**meta, "shard": None}:
        return None
    records = read_records(out_dir / "records.jsonl")
    if {r["episode_id"] for r in records} != {str(e.episode_id) for e in episodes}:
        return None
    return summarise_records(in_episode_order(records, episodes))


def episode_policy(config: EvalConfig, models: Models, bench: Benchmark, episode, words, rng,
                   keep_maps: bool = False):
    """The policy ``config`` names for one episode (planner, random ghost or teacher)."""
    if config.policy == "teacher":
        return make_teacher(TEACHERS[config.dataset], bench.navmesh(episode.scene_id), episode,
                            bench.gt_locations(config.dataset, config.split).get(str(episode.episode_id)))
    if config.policy == "random":
        from dgnav.agent.policies import RandomGhostPolicy

        return RandomGhostPolicy(rng)
    from dgnav.agent.policies import PlannerPolicy

    return PlannerPolicy(models.planner, models.view_encoder, words, keep_maps=keep_maps)


def evaluate(bench_root, out_dir, config: EvalConfig, models: Models, progress: bool = True,
             shard: tuple[int, int] | None = None, fingerprint: dict | None = None, lockstep: int = 1) -> dict:
    """Run (or finish) an evaluation into ``out_dir``; returns the summary of all its records.

    ``shard=(r, n)`` keeps the episodes whose index k has k % n == r. Episode k's seed is
    (seed, k) whatever the sharding, so shards merge into the unsharded records (exactly, but for float
    rounding in the planner's scores: a shard's worker runs one torch thread).
    ``lockstep`` > 1 runs that many episodes at once in lock-step
    (:func:`~dgnav.agent.map_agent.run_episodes`), the planner deciding for all of them in one
    batched forward; the records are the same up to float rounding in the planner's scores
    (a near-tie may then flip). Records are appended as episodes finish and, when the run ends,
    rewritten in episode order (:func:`in_episode_order`), the order the summary takes them in."""
    if lockstep < 1:
        raise ConfigError(f"evaluate: lockstep must be >= 1, got {lockstep}")
    out_dir = Path(out_dir)
    bench = Benchmark(bench_root)
    episodes, gt = checked_episodes(bench, config)
    meta = _meta(bench_root, config, fingerprint, shard)
    if shard is None and (done := _finished(out_dir, meta, episodes)) is not None:
        return done  # e.g. made by evaluate_parallel
    _claim(out_dir, meta)
    texts = [e.instruction.instruction_text for e in episodes]
    if config.shuffle_instructions:
        perm = shuffled_across_paths([e.trajectory_id for e in episodes], np.random.default_rng([config.seed, 99]))
        texts = [texts[i] for i in perm]
    records_path = out_dir / "records.jsonl"
    done = {r["episode_id"] for r in read_records(records_path)}
    agent = MapAgentConfig(max_planning_steps=config.planning_steps, gamma=config.gamma)
    todo = [(k, e) for k, e in enumerate(episodes)
            if str(e.episode_id) not in done and (shard is None or k % shard[1] == shard[0])]
    scenes = bench.scenes(sorted({e.scene_id for _, e in todo})) if todo else []
    envs = [NavEnv(scenes) for _ in range(min(lockstep, len(todo)))]
    bar = tqdm(total=len(todo), desc=f"eval {config.policy} {config.split}", disable=not progress)

    shadows: dict[int, TeacherShadow] = {}  # job index -> its shadow, whose notes go into the record

    def jobs():
        for i, (k, e) in enumerate(todo):
            rng = np.random.default_rng([config.seed, k])
            words = models.words_of([texts[k]])[0] if config.policy == "planner" else None
            policy = episode_policy(config, models, bench, e, words, rng)
            if config.teacher_shadow:
                policy = shadows[i] = TeacherShadow(policy, GeodesicTeacher(bench.navmesh(e.scene_id), e.goal_xy),
                                                    config.teacher_first, config.teacher_mix,
                                                    np.random.default_rng([config.seed, k, 1]))
            yield {"episode": e, "waypoints": models.waypoints_for(e.scene_id), "rng": rng, "policy": policy,
                   "reference_xy": gt.get(str(e.episode_id))}

    def on_record(i: int, rec) -> None:
        shadow = {"shadow": shadows.pop(i).steps} if i in shadows else {}
        append_record(records_path, {**rec.to_dict(), "instruction": texts[todo[i][0]], **shadow})
        bar.update()

    batched = None
    if lockstep > 1 and config.policy == "planner":
        from dgnav.agent.policies import PlannerPolicy

        batched = PlannerPolicy.decide_batch  # lockstep 1 keeps decide() and its per-episode cache
        if config.teacher_shadow:
            batched = TeacherShadow.shadowed(batched)
    try:
        run_episodes(envs, jobs(), batched, agent, on_record)
    finally:
        bar.close()
        for env in envs:
            env.close()
    mine = [e for k, e in enumerate(episodes) if shard is None or k % shard[1] == shard[0]]
    ids = {str(e.episode_id) for e in mine}
    records = in_episode_order([r for r in read_records(records_path) if r["episode_id"] in ids], mine)
    write_records(records_path, records)
    return summarise_records(records)


def _run_shard(args) -> int:
    bench_root, out_dir, config, make_models, r, n, fingerprint, lockstep = args
    import torch

    torch.set_num_threads(1)
    evaluate(bench_root, out_dir, config, make_models(), progress=False, shard=(r, n), fingerprint=fingerprint,
             lockstep=lockstep)
    return r


def evaluate_parallel(bench_root, out_dir, config: EvalConfig, make_models, workers: int = 2,
                      progress: bool = True, fingerprint: dict | None = None, min_per_worker: int = 8,
                      lockstep: int = 1) -> dict:
    """:func:`evaluate` split over ``workers`` processes (``make_models()`` builds the models in
    each; it must be picklable), at most one per ``min_per_worker`` episodes
    (a worker takes about 3 s to load its models). Shards live in ``out_dir/shard_<r>/``, each resumable; their
    records are merged, in episode order, into ``out_dir/records.jsonl``; a folder that holds every
    episode's records already is answered from them, whatever worker count made it. A worker's exception
    is re-raised here with the worker's traceback attached. ``lockstep``: episodes run at once in
    each process (see :func:`evaluate`)."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    if lockstep < 1:
        raise ConfigError(f"evaluate: lockstep must be >= 1, got {lockstep}")
    out_dir = Path(out_dir)
    episodes, _ = checked_episodes(Benchmark(bench_root), config)  # before any worker starts or file is written
    workers = min(workers, max(1, len(episodes) // min_per_worker))
    if workers <= 1:  # (which answers a finished folder itself)
        return evaluate(bench_root, out_dir, config, make_models(), progress, fingerprint=fingerprint,
                        lockstep=lockstep)
    meta = _meta(bench_root, config, fingerprint, (0, workers))
    if (done := _finished(out_dir, meta, episodes)) is not None:
        return done  # finished before, with this or another number of workers
    _claim(out_dir, meta)  # an unfinished run resumes with its own count
    jobs = [(bench_root, out_dir / f"shard_{r}", config, make_models, r, workers, fingerprint, lockstep)
            for r in range(workers)]
    with ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn")) as pool:
        list(tqdm(pool.map(_run_shard, jobs), total=workers, desc=f"eval shards ({config.policy})",
                  disable=not progress))
    records = {rec["episode_id"]: rec for r in range(workers)
               for rec in read_records(out_dir / f"shard_{r}" / "records.jsonl")}
    if set(records) != {str(e.episode_id) for e in episodes}:
        raise DatasetError(f"{out_dir}: the shards hold {len(records)} of {len(episodes)} episodes")
    records = in_episode_order(list(records.values()), episodes)
    write_records(out_dir / "records.jsonl", records)
    return summarise_records(records)
