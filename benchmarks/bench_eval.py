"""Evaluation benchmark: episodes per second of the learned agent, and where a step's time goes.

Run: .venv/bin/python benchmarks/bench_eval.py [--profile quick] [--planner dgnav_reading] [--episodes 32]
     [--lockstep 4] [--threads 1]

Runs the planner policy on val_unseen episodes (spread evenly over the split, so every house is
visited) with the models ``dgnav eval`` builds (:class:`~dgnav.train.run_models.ModelSpec`: the
profile's trained planner, view encoder and waypoint predictor, each episode's own instruction
through the run's MiniLM cache), so the routes, and with them the metrics' shortest paths, are
those of an evaluation. Without that trained planner in the run folder, fresh models and random
word features stand in: the per-step costs are the same, but such a planner wanders.

Each component is timed, exclusively, through wrappers: render (panoramas), waypoints (predictor
+ NMS), graph (TopoGraph update), encode (view encoder per visited panorama), planner (step
record + forward), control (low-level actions), world (a house's pybullet world and navmesh, built
once per house and process), and other (the rest: each episode's goal distance field and metrics,
the loop). One untimed warm-up episode on its own environment runs first, so one-time costs of the
process (torch's lazy imports on the first attention call, ~1 s) are not charged to the timed ones.
Prints episodes per second, milliseconds per planning step per component, and total time over
pure rendering time: first with the world building charged as an evaluation worker pays it (a
worker builds a house's world once for all its episodes there: 7.5 in quick val_unseen with 2
workers, 84 in the full profile), then without it, then with this run's own (a house's world for
about two episodes).
``--lockstep B`` runs B episodes at once (:func:`~dgnav.agent.map_agent.run_episodes`), the
planner deciding for all of them in one batched forward. torch runs with ``--threads`` threads,
one by default, as in each ``dgnav eval`` worker.
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict

import numpy as np
import torch

import dgnav.sim.env as env_module
from dgnav.agent.map_agent import MapAgentConfig, run_episode, run_episodes
from dgnav.agent.policies import PlannerPolicy
from dgnav.data.store import Benchmark
from dgnav.eval.evaluate import episode_subset
from dgnav.mapping.topo_graph import TopoGraph
from dgnav.mapping.waypoints import WaypointPredictor
from dgnav.model.policy import DGNavPlanner
from dgnav.model.view_encoder import ViewEncoder
from dgnav.run_paths import RunPaths
from dgnav.sim.env import NavEnv
from dgnav.sim.navmesh import NavMesh
from dgnav.train.run_models import ModelSpec

TIMES: dict[str, float] = defaultdict(float)
EVAL_WORKERS = 2  # as the notebooks evaluate: each worker builds a house's world once for its episodes there
_NESTED: list[float] = []  # time of the timed calls inside each running timed call


def timed(name, fn):
    """``fn`` charging its exclusive time to ``name`` (timed calls inside it are charged to theirs)."""
    def wrapper(*args, **kwargs):
        t0 = time.perf_counter()
        _NESTED.append(0.0)
        try:
            return fn(*args, **kwargs)
        finally:
            spent, inner = time.perf_counter() - t0, _NESTED.pop()
            TIMES[name] += spent - inner
            if _NESTED:
                _NESTED[-1] += spent
    return wrapper


def models_and_words(profile: str, planner_name: str, episodes):
    """(waypoint predictor, view encoder, planner, one (L, D) word array per episode): the trained
    models and instructions of ``dgnav eval``, or fresh models and random words without a trained planner."""
    if (RunPaths(profile).planner_dir(planner_name) / "planner.pt").exists():
        models = ModelSpec(profile, planner_name=planner_name)()
        words = models.words_of([e.instruction.instruction_text for e in episodes])
        return models.waypoints_for(episodes[0].scene_id), models.view_encoder, models.planner, words
    print(f"no trained planner {planner_name!r} in runs/{profile}: fresh models, random words")
    rng = np.random.default_rng(0)
    words = [rng.normal(size=(30, 384)).astype(np.float32) for _ in episodes]
    return WaypointPredictor().eval(), ViewEncoder().eval(), DGNavPlanner().eval(), words


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--profile", default="quick")
    parser.add_argument("--episodes", type=int, default=32, help="val_unseen episodes, spread evenly over the split")
    parser.add_argument("--planner", default="dgnav")
    parser.add_argument("--lockstep", type=int, default=1, help="episodes run at once, the planner batched")
    parser.add_argument("--threads", type=int, default=1,
                        help="torch threads (default 1: each `dgnav eval` worker runs with one)")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    bench = Benchmark(RunPaths(args.profile).benchmark)
    split = bench.episodes("R2R_CE", "val_unseen")
    episodes = episode_subset(split, args.episodes)  # spread over the houses
    predictor, encoder, planner, words = models_and_words(args.profile, args.planner, episodes)
    scenes = bench.scenes(sorted({e.scene_id for e in episodes}))
    envs = [NavEnv(scenes) for _ in range(args.lockstep)]
    warm_env = NavEnv(scenes)  # the warm-up: untimed, and its world is not reused
    run_episode(warm_env, episodes[0], predictor, PlannerPolicy(planner, encoder, words[0]), MapAgentConfig(),
                np.random.default_rng(0))
    warm_env.close()
    for env in envs:
        env.observe = timed("render", env.observe)
        env.act = timed("control", env.act)
    predictor.candidates = timed("waypoints", predictor.candidates)
    original_update, original_world, original_navmesh = TopoGraph.update, env_module.World, NavMesh.from_scene
    TopoGraph.update = timed("graph", original_update)
    env_module.World = timed("world", original_world)  # built lazily by the first render in a house
    NavMesh.from_scene = timed("world", original_navmesh)
    steps = 0
    t0 = time.perf_counter()
    if args.lockstep == 1:
        for k, e in enumerate(episodes):
            policy = PlannerPolicy(planner, encoder, words[k])
            policy.on_visit = timed("encode", policy.on_visit)
            policy.decide = timed("planner", policy.decide)
            rec = run_episode(envs[0], e, predictor, policy, MapAgentConfig(), np.random.default_rng(k))
            steps += rec.planning_steps
    else:
        jobs = []
        for k, e in enumerate(episodes):
            policy = PlannerPolicy(planner, encoder, words[k])
            policy.on_visit = timed("encode", policy.on_visit)
            jobs.append({"episode": e, "waypoints": predictor, "policy": policy, "rng": np.random.default_rng(k)})
        recs = run_episodes(envs, jobs, timed("planner", PlannerPolicy.decide_batch), MapAgentConfig())
        steps = sum(r.planning_steps for r in recs)
    total = time.perf_counter() - t0
    TopoGraph.update, env_module.World, NavMesh.from_scene = original_update, original_world, original_navmesh
    for env in envs:
        env.close()
    print(f"{len(episodes)} episodes (lock-step {args.lockstep}), {steps} planning steps in {total:.1f} s: "
          f"{len(episodes) / total:.3f} episodes/s, {1e3 * total / steps:.1f} ms per planning step")
    other = total - sum(TIMES.values())
    for name in ("render", "waypoints", "graph", "encode", "planner", "control", "world"):
        print(f"  {name:<10} {1e3 * TIMES[name] / steps:8.2f} ms/step  ({100 * TIMES[name] / total:5.1f} %)")
    print(f"  {'other':<10} {1e3 * other / steps:8.2f} ms/step  ({100 * other / total:5.1f} %)")
    houses = len(scenes)
    print(f"world: {houses} houses' pybullet worlds and navmeshes built, "
          f"{1e3 * TIMES['world'] / houses:.0f} ms a house ({len(episodes) / houses:.1f} episodes a house here)")
    per_worker = len(split) / len({e.scene_id for e in split}) / EVAL_WORKERS  # episodes a house and worker
    as_eval = total - TIMES["world"] * (1 - len(episodes) / houses / per_worker)
    print(f"total / render time as a `dgnav eval --workers {EVAL_WORKERS}` worker pays it (a house's world built "
          f"once for {per_worker:.1f} of the split's episodes): {as_eval / TIMES['render']:.2f}; without the world "
          f"building: {(total - TIMES['world']) / TIMES['render']:.2f}; with this run's world building (once a "
          f"house for {len(episodes) / houses:.1f} episodes): {total / TIMES['render']:.2f}")


if __name__ == "__main__":
    main()
