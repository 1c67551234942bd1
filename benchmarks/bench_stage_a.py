"""Stage A preparation of one house: where teacher recording and relabelling spend their time.

Run: .venv/bin/python benchmarks/bench_stage_a.py [--profile smoke|quick] [--house house_000000]
     [--paths 4] [--rollouts 4] [--collection DIR] [--skip recording|relabelling]
     [--profile-out FILE]

Recording: the train collection's shard function (:func:`dgnav.train.offline._collect_shard`,
one process, the profile's rollouts per path) for the first ``--paths`` train paths of the house,
its bytes written to a temporary folder. Relabelling: :func:`dgnav.train.relabel.relabel_goals`
(one process) of the first ``--rollouts`` train rollouts of the house
from the profile's recorded collection (``runs/<profile>/rollouts/R2R_CE/seed0/train``, or
``--collection``; only read), into a temporary folder. Nothing is written under ``runs/``.

Phases are timed by wrapping the functions that do them (this script only; the library carries no
timing code). A phase's time is its own: time spent in a phase nested inside it (e.g. the distance
fields a shortest path computes) is charged to the inner one. "other" is the rest of the wall time
(the loops themselves, record bookkeeping). "distance fields: fast marching" counts the solves,
"distance fields: lookups" every field asked for (cache hits included) and a solve's set-up.
Prints a markdown table per stage: seconds, share of the stage's wall time, calls. The machine is
shared and noisy: compare runs made back to back (e.g. the code before a change, from a copy of
``src`` put first on ``PYTHONPATH``, then after).
"""

from __future__ import annotations

import argparse
import functools
import inspect
import io
import tempfile
import time
from collections import Counter, defaultdict
from contextlib import contextmanager
from pathlib import Path

import torch


class Phases:
    """Exclusive wall time (s) and call counts of named phases, from wrapped functions."""

    def __init__(self):
        self.seconds: dict[str, float] = defaultdict(float)
        self.calls: Counter = Counter()
        self._stack: list[str] = []
        self._since = 0.0
        self._undo: list[tuple] = []

    @contextmanager
    def phase(self, name: str):
        """Charge the time inside to ``name`` (and pause the enclosing phase)."""
        now = time.perf_counter()
        if self._stack:
            self.seconds[self._stack[-1]] += now - self._since
        self._stack.append(name)
        self._since = now
        self.calls[name] += 1
        try:
            yield
        finally:
            now = time.perf_counter()
            self.seconds[self._stack.pop()] += now - self._since
            self._since = now

    def wrap(self, owner, attr: str, name: str) -> None:
        """Time every call of ``owner.attr`` (a module function, or a class's method, classmethod or
        staticmethod) as phase ``name`` until :meth:`restore`."""
        static = inspect.getattr_static(owner, attr)
        original = getattr(owner, attr)
        target = static.__func__ if isinstance(static, (classmethod, staticmethod)) else original

        @functools.wraps(target)
        def timed(*args, **kwargs):
            with self.phase(name):
                return target(*args, **kwargs)

        setattr(owner, attr, type(static)(timed) if isinstance(static, (classmethod, staticmethod)) else timed)
        self._undo.append((owner, attr, static))

    def restore(self) -> None:
        for owner, attr, static in reversed(self._undo):
            setattr(owner, attr, static)
        self._undo.clear()

    def table(self, title: str, order: list[str]) -> str:
        total = sum(self.seconds.values())
        rows = [f"| {title} | s | share | calls |", "|---|---:|---:|---:|"]
        for name in order + sorted(set(self.seconds) - set(order)):
            if name in self.seconds:
                s = self.seconds[name]
                calls = self.calls[name] if name != "other" else ""
                rows.append(f"| {name} | {s:.2f} | {100 * s / total:.1f} % | {calls} |")
        rows.append(f"| **total** | **{total:.2f}** | 100 % | |")
        return "\n".join(rows)


RECORDING = ["model loading", "scene loading", "render", "waypoints", "encode", "graph", "teacher",
             "distance fields: fast marching", "distance fields: lookups", "shortest paths", "control", "metrics",
             "write", "other"]
RELABELLING = ["scene loading", "distance fields: fast marching", "distance fields: lookups",
               "shortest paths: descent", "shortest paths: string pulling", "walked prefix", "record decoding",
               "teacher labels", "analyse_path", "instruction generation", "path measures", "packing", "write",
               "other"]


def wrap_common(phases: Phases) -> None:
    """The geodesic and scene-loading phases both stages share."""
    import skfmm

    from dgnav.data.store import Benchmark
    from dgnav.sim.navmesh import NavMesh

    phases.wrap(NavMesh, "from_scene", "scene loading")
    phases.wrap(Benchmark, "scene", "scene loading")
    phases.wrap(Benchmark, "navgraph", "scene loading")
    phases.wrap(NavMesh, "distance_field", "distance fields: lookups")
    phases.wrap(skfmm, "distance", "distance fields: fast marching")


def wrap_recording(phases: Phases) -> None:
    import dgnav.agent.map_agent as map_agent
    import dgnav.agent.policies as policies
    import dgnav.mapping.waypoints as waypoints
    import dgnav.model.view_encoder as view_encoder
    import dgnav.train.offline as offline
    from dgnav.agent.controller import Controller
    from dgnav.agent.teacher import GeodesicTeacher
    from dgnav.mapping.topo_graph import TopoGraph
    from dgnav.mapping.waypoints import WaypointPredictor
    from dgnav.model.batch import StepRecord
    from dgnav.model.view_encoder import ViewEncoder
    from dgnav.sim.env import NavEnv
    from dgnav.sim.navmesh import NavMesh
    from dgnav.sim.world import World

    wrap_common(phases)
    phases.wrap(waypoints, "load_predictor", "model loading")
    phases.wrap(view_encoder, "load_view_encoder", "model loading")
    phases.wrap(World, "__init__", "scene loading")
    phases.wrap(NavEnv, "observe", "render")
    phases.wrap(WaypointPredictor, "candidates", "waypoints")
    phases.wrap(ViewEncoder, "encode", "encode")
    for attr in ("update", "consume_ghost", "set_stop_prob"):
        phases.wrap(TopoGraph, attr, "graph")
    phases.wrap(policies, "step_record", "graph")
    phases.wrap(GeodesicTeacher, "choose", "teacher")
    phases.wrap(GeodesicTeacher, "stop_score", "teacher")
    phases.wrap(NavMesh, "shortest_path", "shortest paths")
    phases.wrap(Controller, "execute_ghost", "control")
    phases.wrap(Controller, "go_to_node_and_stop", "control")
    phases.wrap(map_agent, "episode_metrics", "metrics")
    phases.wrap(StepRecord, "to_dict", "write")
    phases.wrap(policies.ViewMemory, "stacked", "write")
    phases.wrap(torch, "save", "write")
    phases.wrap(offline, "atomic_write_bytes", "write")


def wrap_relabelling(phases: Phases) -> None:
    import dgnav.data.instructions as instructions
    import dgnav.data.path_facts as path_facts
    import dgnav.data.sub_instructions as sub_instructions
    import dgnav.train.relabel as relabel
    from dgnav.sim.navmesh import NavMesh

    wrap_common(phases)
    phases.wrap(NavMesh, "shortest_path", "shortest paths: descent")
    phases.wrap(NavMesh, "_string_pull", "shortest paths: string pulling")
    phases.wrap(NavMesh, "_pull_taut", "shortest paths: string pulling")
    phases.wrap(relabel, "walked_route", "walked prefix")
    if hasattr(relabel, "WalkedPrefixes"):  # the prefixes built leg by leg (issue 50)
        phases.wrap(relabel.WalkedPrefixes, "upto", "walked prefix")
    for attr in ("token_positions", "recover_heading"):
        phases.wrap(relabel, attr, "record decoding")
    phases.wrap(relabel, "teacher_label", "teacher labels")
    phases.wrap(path_facts, "analyse_path", "analyse_path")
    phases.wrap(instructions, "generate_instruction", "instruction generation")
    phases.wrap(sub_instructions, "along_path_m", "path measures")
    phases.wrap(relabel, "asdict", "packing")
    phases.wrap(relabel, "write_json", "write")


def house_paths(bench, cfg, house: str, count: int) -> list[str]:
    """The first ``count`` trajectory ids of the collection's paths in ``house``."""
    from dgnav.data.episode import episodes_by_path

    ids = [t for t, group in episodes_by_path(cfg.episodes(bench)).items() if group[0].scene_id == house]
    if not ids:
        raise SystemExit(f"no {cfg.split} paths in {house}")
    return ids[:count]


def house_rollouts(folder: Path, episodes: dict, house: str, count: int) -> list[dict]:
    """The first ``count`` recorded rollouts in ``house`` (shards read in order, as few as needed)."""
    from dgnav.train.offline import load_rollouts

    out = []
    for shard in sorted(folder.glob("shard_*.pt")):
        out += [r for r in load_rollouts([shard]) if episodes[r["episode_id"]].scene_id == house]
        if len(out) >= count:
            break
    if not out:
        raise SystemExit(f"{folder}: no recorded rollouts in {house} (record the profile's Stage A first)")
    return out[:count]


def bench_recording(paths, house: str, count: int, out: Path) -> tuple[Phases, str]:
    from dgnav.data.store import Benchmark
    from dgnav.io import atomic_write_bytes
    from dgnav.train.offline import _collect_shard
    from dgnav.train.stage_a_data import stage_a_configs

    cfg = stage_a_configs(paths.profile)["train"]
    ids = house_paths(Benchmark(paths.benchmark), cfg, house, count)
    phases = Phases()
    wrap_recording(phases)
    try:
        with phases.phase("other"):
            data = _collect_shard((str(paths.benchmark), ids, 0, cfg, str(paths.predictor), str(paths.view_encoder)))
            with phases.phase("write"):
                atomic_write_bytes(out / "shard_00000.pt", data)
    finally:
        phases.restore()
    rollouts = torch.load(io.BytesIO(data), weights_only=False)["rollouts"]
    steps = sum(len(r["records"]) for r in rollouts)
    return phases, f"{len(ids)} paths, {len(rollouts)} rollouts, {steps} recorded steps"


def bench_relabelling(paths, house: str, count: int, collection: Path, out: Path) -> tuple[Phases, str]:
    from dgnav.data.store import Benchmark
    from dgnav.train.relabel import RelabelConfig, relabel_goals

    episodes = Benchmark(paths.benchmark).episodes("R2R_CE", "train")
    by_id = {str(e.episode_id): e for e in episodes}
    rollouts = house_rollouts(collection, by_id, house, count)
    for r in rollouts:
        r.pop("views")  # relabelling reads the records only
    phases = Phases()
    wrap_relabelling(phases)
    try:
        with phases.phase("other"):
            steps = relabel_goals(paths.benchmark, "R2R_CE", rollouts, out, RelabelConfig(),
                                  workers=1, progress=False, episodes=episodes)
    finally:
        phases.restore()
    recorded = sum(len(r["records"]) for r in rollouts)
    return phases, f"{len(rollouts)} rollouts, {recorded} recorded steps, {len(steps)} relabelled steps"


def main():
    from dgnav.data.store import Benchmark
    from dgnav.run_paths import RunPaths

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--profile", default="smoke", choices=("smoke", "quick"))
    parser.add_argument("--house", default=None, help="a train house (default: the benchmark's first)")
    parser.add_argument("--paths", type=int, default=4, help="train paths recorded")
    parser.add_argument("--rollouts", type=int, default=4, help="recorded rollouts relabelled")
    parser.add_argument("--collection", default=None,
                        help="recorded train rollouts to relabel (default: the profile's Stage A train collection)")
    parser.add_argument("--skip", choices=("recording", "relabelling"), default=None)
    parser.add_argument("--profile-out", default=None, help="also write a cProfile of the whole run here")
    args = parser.parse_args()
    torch.set_num_threads(1)
    paths = RunPaths(args.profile)
    house = args.house or Benchmark(paths.benchmark).scene_ids("train")[0]
    profiler = None
    if args.profile_out:
        import cProfile

        profiler = cProfile.Profile()
        profiler.enable()
    with tempfile.TemporaryDirectory(prefix="bench_stage_a_") as tmp:
        tmp = Path(tmp)
        if args.skip != "recording":
            phases, what = bench_recording(paths, house, args.paths, tmp / "rollouts")
            print(f"\n### Teacher recording [{args.profile}] {house}: {what}\n")
            print(phases.table("recording phase", RECORDING))
        if args.skip != "relabelling":
            collection = Path(args.collection) if args.collection else paths.rollouts("R2R_CE", "train")
            phases, what = bench_relabelling(paths, house, args.rollouts, collection, tmp / "relabel")
            print(f"\n### Relabelling [{args.profile}] {house}: {what}\n")
            print(phases.table("relabelling phase", RELABELLING))
    if profiler is not None:
        profiler.disable()
        profiler.dump_stats(args.profile_out)


if __name__ == "__main__":
    main()
