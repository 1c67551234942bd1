"""Relabelled goals: more (instruction, label) pairs for Stage A's recorded states, no rendering.

In Stage A (:mod:`dgnav.train.offline`) every recorded state has one label, and all the
instructions a rollout draws describe one path, so the place alone predicts the label. A
recorded train step k is also a map the planner could have built on the way to another goal.
For a new goal g' (a navigation-graph node ``min_goal_m``-``max_goal_m`` of geodesic distance from
the agent, at random) the path is the route the rollout walked so far, then the shortest path
on to g'. The instruction generator (:mod:`dgnav.data.instructions`, with sub-instructions)
writes an instruction for that path, and the geodesic teacher labels step k for g' (STOP
within 1.5 m, else the ghost geodesically nearest g': :meth:`GeodesicTeacher.choose_among`).
One state then carries instructions whose correct actions differ; the words decide the label.

Quick profile, one goal per step: 13015 relabelled steps from the 1440 train rollouts, 66 % of
them with another label than the state's own (docs/findings.md, "Relabelled goals").

The ghosts' world positions come from the record's position features and the agent's heading
(``StepRecord.heading_rad``). Collections made before the heading was recorded get it back from
the visited nodes (:func:`recover_heading`); the teacher's label for the rollout's own goal,
recomputed from those ghost positions, is counted against the recorded one as a check
(quick: 13007 of 13015 agree).

Steps are written in chunks of ``chunk_size`` rollouts (``chunk_00000.json.gz``, atomically), so
a killed relabelling resumes at the first missing chunk. :func:`relabel_collections` relabels
several collections (Stage A's train rollouts and its augmented paths') in one pool, the chunks that
start in one house on one worker, so each goal node's distance field is marched once for all of
them: the quick recipe's two collections in 7.3-8.2 min against 9.3-9.8 one after the other, every
chunk file the same. R2R only: the RxR teacher follows a
reference path, which a relabelled goal does not have.
"""

from __future__ import annotations

import gzip
import json
import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from dgnav.agent.graph_inputs import token_polar, token_positions
from dgnav.agent.teacher import GeodesicTeacher
from dgnav.errors import ConfigError, DatasetError, SceneError
from dgnav.io import sha256_file, write_json
from dgnav.model.batch import StepRecord


@dataclass(frozen=True)
class RelabelConfig:
    goals_per_step: int = 1
    min_goal_m: float = 0.5  # geodesic distance from the agent to a new goal
    max_goal_m: float = 12.0
    seed: int = 0
    chunk_size: int = 40  # rollouts per chunk file

    def __post_init__(self):
        if self.goals_per_step < 1 or self.chunk_size < 1:
            raise ConfigError("RelabelConfig needs goals_per_step and chunk_size >= 1")
        if not 0 <= self.min_goal_m < self.max_goal_m:
            raise ConfigError(f"RelabelConfig needs 0 <= min_goal_m < max_goal_m, got {self.min_goal_m}, "
                              f"{self.max_goal_m}")

    def to_dict(self) -> dict:
        """The config as fingerprinted in a relabelling's ``meta.json``."""
        return asdict(self)


@dataclass(frozen=True)
class RelabelledStep:
    rollout: int  # index in the train rollouts (load_rollouts order)
    step: int  # record index in that rollout
    goal_xy: tuple[float, float]  # the new goal (a navigation-graph node)
    text: str
    label: int  # the teacher's token index for the new goal (0 = STOP)
    subs: tuple[tuple[int, int, float], ...]  # sub-instructions: char [start, end), at_m along the new path
    progress_m: float  # the agent's position along the new path


def recover_heading(record: StepRecord, visited_xy: np.ndarray, start_heading_rad: float) -> float:
    """The agent's heading at ``record``: the one (on a 0.25 deg grid) that puts its visited nodes,
    placed by their bearing and distance, nearest to positions the rollout occupied
    (``visited_xy`` (K, 2), the rollout's positions up to and including this step)."""
    bearing, dist = (a[:record.num_visited] for a in token_polar(record))
    far = dist > 0.3
    if len(visited_xy) == 1 or not far.any():
        return start_heading_rad
    h = np.linspace(-math.pi, math.pi, 1440, endpoint=False)[:, None]  # (H, 1)
    angle = h + bearing[far]  # (H, V)
    q = visited_xy[-1] + np.stack([dist[far] * np.cos(angle), dist[far] * np.sin(angle)], -1)  # (H, V, 2)
    err = np.linalg.norm(q[:, :, None] - visited_xy[None, None], axis=-1).min(-1).sum(-1)  # (H,)
    return float(h[int(np.argmin(err)), 0])


def teacher_label(teacher: GeodesicTeacher, record: StepRecord, ghosts_xy: np.ndarray) -> int:
    """Token index (0 = STOP) of the teacher's choice at ``record`` among ghosts at ``ghosts_xy`` (G, 2)."""
    choice = teacher.choose_among(record.position_xy, dict(zip(record.ghost_ids, map(tuple, ghosts_xy))))
    return 0 if choice is None else 1 + record.num_visited + record.ghost_ids.index(choice)


def walked_route(navmesh, positions: np.ndarray) -> np.ndarray:
    """The route through a rollout's positions (K, 2), each leg a shortest path (the controller walks the map)."""
    return np.concatenate([positions[:1]] + [walked_leg(navmesh, a, b) for a, b in zip(positions[:-1], positions[1:])])


def walked_leg(navmesh, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The points (L, 2) :func:`walked_route` adds for the move from a to b (none for a move < 1 um;
    the shortest path without its start; b alone when no path is found)."""
    if np.linalg.norm(b - a) < 1e-6:
        return np.empty((0, 2))
    try:
        return navmesh.shortest_path(a, b)[1:]
    except SceneError:
        return b[None]


class WalkedPrefixes:
    """:func:`walked_route` of a rollout's first positions, for growing prefixes: each leg is
    computed once per rollout (the prefix up to step k shares its legs with every shorter one)."""

    def __init__(self, navmesh, positions: np.ndarray):
        self.navmesh = navmesh
        self.positions = positions
        self._legs = [positions[:1]]  # leg k: the points added for the move into positions[k]

    def upto(self, b: int) -> np.ndarray:
        """``walked_route(navmesh, positions[:b + 1])``."""
        while len(self._legs) <= b:
            k = len(self._legs)
            self._legs.append(walked_leg(self.navmesh, self.positions[k - 1], self.positions[k]))
        return np.concatenate(self._legs[:b + 1])


FIELD_CACHE_BYTES = 256 * 2 ** 20  # distance fields a relabelling worker keeps for its house (LRU)


def keep_house_fields(navmesh) -> None:
    """Let ``navmesh`` keep as many distance fields as fit :data:`FIELD_CACHE_BYTES` (at least its
    own setting): a house's steps draw their goals from its few hundred navigation-graph nodes, and
    each goal's field is one fast-marching solve (quick profile's train houses: 0.14-1.1 MiB a field,
    so 228 or more are kept; the 40 rollouts of quick house_000000, recorded with the smoke models,
    ask for 286 distinct fields: 647 solves with the navmesh's own 8 kept, 286 with this)."""
    navmesh.field_cache_size = max(navmesh.field_cache_size, FIELD_CACHE_BYTES // navmesh.field_nbytes)


def _relabel_chunk(args, bench=None) -> tuple[list[dict], tuple[int, int]]:
    """Relabelled steps of some rollouts (records only), and (own-goal labels agreeing, checked).
    ``bench``: a :class:`~dgnav.data.store.Benchmark` of ``args``' root whose navmeshes (and the
    distance fields they keep) earlier chunks used; default a new one."""
    from dgnav.data.augment import STYLE
    from dgnav.data.instructions import generate_instruction
    from dgnav.data.path_facts import analyse_path
    from dgnav.data.store import Benchmark
    from dgnav.data.sub_instructions import along_path_m

    bench_root, dataset, rollouts, first, cfg, episodes = args  # episodes: id -> Episode of these rollouts
    bench = bench if bench is not None else Benchmark(bench_root)
    out, agree, checked, house = [], 0, 0, None
    for n, r in enumerate(rollouts):
        i = first + n
        e = episodes[r["episode_id"]]
        spec, navmesh = bench.scene(e.scene_id), bench.navmesh(e.scene_id)
        if navmesh is not house:  # the rollouts come house by house: keep the fields of one
            if house is not None:
                house.clear_fields()
            keep_house_fields(navmesh)
            house = navmesh
        nodes = bench.navgraph(e.scene_id).nodes
        cells = navmesh.grid.cell_of(nodes)
        positions = np.array([rec.position_xy for rec in r["records"]], float)
        walked = WalkedPrefixes(navmesh, positions)
        rng = np.random.default_rng([cfg.seed, i])
        for k, rec in enumerate(r["records"]):
            if rec.label < 0:
                continue
            here = positions[k]
            heading = rec.heading_rad if rec.heading_rad is not None else \
                recover_heading(rec, positions[:k + 1], e.start_heading_rad)
            ghosts = token_positions(rec, here, heading)[rec.num_visited:]
            agree += teacher_label(GeodesicTeacher(navmesh, e.goal_xy), rec, ghosts) == rec.label
            checked += 1
            start = here if navmesh.is_navigable(here) else navmesh.snap(here)
            if start is None:
                continue
            d_nodes = navmesh.distance_field(start, within_m=cfg.max_goal_m)[cells]
            near = np.flatnonzero((d_nodes >= cfg.min_goal_m) & (d_nodes <= cfg.max_goal_m))
            if not len(near):
                continue
            prefix = walked.upto(k)
            for goal in nodes[rng.choice(near, size=min(cfg.goals_per_step, len(near)), replace=False)]:
                try:
                    path = np.concatenate([prefix, navmesh.shortest_path(here, goal)[1:]])
                except SceneError:
                    continue
                gen = generate_instruction(analyse_path(spec, path, e.start_heading_rad), rng, STYLE[dataset])
                label = teacher_label(GeodesicTeacher(navmesh, goal), rec, ghosts)
                subs = tuple((int(s.start), int(s.end), float(s.at_m)) for s in gen.sub_instructions)
                out.append(asdict(RelabelledStep(i, k, (float(goal[0]), float(goal[1])), gen.text, label, subs,
                                                 float(along_path_m(path, here)))))
    return out, (agree, checked)


def _relabel_house(jobs: list) -> list[tuple[list[dict], tuple[int, int]]]:
    """:func:`_relabel_chunk` of chunks (of any collections) that start in one house, one after
    another on one Benchmark: the house's distance fields, one fast-marching solve per goal node,
    then serve all of them (quick, both collections: 9455 goal fields when each chunk marches its
    own, 5502 distinct goals)."""
    from dgnav.data.store import Benchmark

    bench = Benchmark(jobs[0][0])
    return [_relabel_chunk(args, bench) for args in jobs]


def relabel_goals(bench_root, dataset: str, rollouts: list[dict], out_dir, config: RelabelConfig | None = None,
                  collection: Path | None = None, workers: int = 1, progress: bool = True,
                  episodes=None) -> list[RelabelledStep]:
    """Relabel (or finish relabelling) the train ``rollouts`` (:func:`~dgnav.train.offline.load_rollouts`
    order) into ``out_dir``; returns every relabelled step. ``collection`` (the rollouts'
    ``collection.json``) is fingerprinted in ``out_dir/meta.json``, so steps relabelled from other
    rollouts are never mixed in. ``episodes`` (default: the benchmark's train split) are the episodes
    the rollouts were recorded for."""
    return relabel_collections(bench_root, dataset, [(rollouts, out_dir, collection)], config, workers, progress,
                               episodes)[0]


def relabel_collections(bench_root, dataset: str, collections: list[tuple], config: RelabelConfig | None = None,
                        workers: int = 1, progress: bool = True, episodes=None) -> list[list[RelabelledStep]]:
    """:func:`relabel_goals` of several collections at once, each ``(rollouts, out_dir, collection)``;
    returns each one's steps. The chunk files are those :func:`relabel_goals` writes for each alone,
    but the chunks of all collections that start in one house are relabelled by one worker, one
    after another, so that house's goal fields are marched once for all of them."""
    from dgnav.data.store import Benchmark

    cfg = config or RelabelConfig()
    if dataset != "R2R_CE":
        raise ConfigError(f"relabelled goals need the geodesic ('spl') teacher of R2R_CE, not {dataset!r}")
    by_id = {str(e.episode_id): e for e in (Benchmark(bench_root).episodes(dataset, "train") if episodes is None
                                            else episodes)}
    metas = []  # every collection is checked before any folder is written
    for rollouts, out_dir, collection in collections:
        meta = {"config": cfg.to_dict(), "rollouts": len(rollouts),
                "collection": sha256_file(collection) if collection is not None else None}
        meta_path = Path(out_dir) / "meta.json"
        if meta_path.exists() and json.loads(meta_path.read_text()) != meta:
            raise ConfigError(f"{meta_path}: these steps were relabelled from other rollouts or with another "
                              f"config; delete the folder to relabel again")
        missing = next((r["episode_id"] for r in rollouts if r["episode_id"] not in by_id), None)
        if missing is not None:
            raise DatasetError(f"rollout of episode {missing!r}: not among the given train episodes "
                               f"({'the benchmark split' if episodes is None else f'{len(by_id)} passed'})")
        metas.append((meta_path, meta))
    paths, houses = [], {}  # per collection its chunk files; house -> [(chunk file, job)] to do
    for (rollouts, out_dir, _), (meta_path, meta) in zip(collections, metas):
        write_json(meta_path, meta)
        out_dir = Path(out_dir)
        firsts = range(0, len(rollouts), cfg.chunk_size)
        paths.append([out_dir / f"chunk_{k:05d}.json.gz" for k in range(len(firsts))])
        for path, first in zip(paths[-1], firsts):
            if not path.exists():
                part = [{"episode_id": r["episode_id"], "records": r["records"]}
                        for r in rollouts[first:first + cfg.chunk_size]]
                job = (str(bench_root), dataset, part, first, cfg,
                       {r["episode_id"]: by_id[r["episode_id"]] for r in part})
                houses.setdefault(by_id[part[0]["episode_id"]].scene_id, []).append((path, job))
    groups = list(houses.values())
    total, todo = sum(map(len, paths)), sum(map(len, groups))
    with tqdm(total=total, initial=total - todo, desc="relabelled goals", disable=not progress) as bar:
        jobs = [[job for _, job in group] for group in groups]
        if workers > 1 and len(jobs) > 1:
            import multiprocessing as mp

            pool = ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"))
            results = pool.map(_relabel_house, jobs)
        else:
            pool, results = None, map(_relabel_house, jobs)
        try:
            for group, done in zip(groups, results):
                for (path, _), (steps, check) in zip(group, done):
                    write_json(path, {"steps": steps, "own_goal_agreement": check})
                bar.update(len(group))
        finally:
            if pool is not None:
                pool.shutdown()
    return [[RelabelledStep(**{**s, "goal_xy": tuple(s["goal_xy"]), "subs": tuple(map(tuple, s["subs"]))})
             for p in ps for s in map(_without_branch, _read_chunk(p)["steps"])] for ps in paths]


def _without_branch(step: dict) -> dict:
    """A stored step without ``branch_from``: chunks written up to fa00987 hold it (None but for the
    removed branch goals)."""
    return {k: v for k, v in step.items() if k != "branch_from"}


def _read_chunk(path: Path) -> dict:
    return json.loads(gzip.decompress(path.read_bytes()))


def own_goal_agreement(out_dir) -> tuple[int, int]:
    """(agreeing, checked): the own-goal label check of a relabelling (see the module docstring)."""
    counts = [_read_chunk(p)["own_goal_agreement"] for p in sorted(Path(out_dir).glob("chunk_*.json.gz"))]
    return sum(a for a, _ in counts), sum(b for _, b in counts)
