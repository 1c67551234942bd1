"""Evaluation benchmark: episodes per second of the learned agent, and where a step's time goes.

Run: .venv/bin/python benchmarks/bench_eval.py [--profile quick] [--episodes 10] [--lockstep 4] [--threads 1]

Runs the planner policy (the profile's trained planner, view encoder and waypoint predictor
when present, otherwise freshly initialised ones: timing does not depend on the weights) on
val_unseen episodes and times each component through wrappers: render (panoramas), waypoints
(predictor + NMS), graph (TopoGraph update), encode (view encoder per visited panorama),
planner (step record + forward) and control (low-level actions), plus everything else
(including building each scene's pybullet world once). One untimed warm-up episode on its own
environment runs first, so one-time costs of the process (torch imports parts of itself lazily on
the first attention call: ~1 s, which a `dgnav eval` worker pays once for hundreds of episodes)
are not charged to the few timed ones; the timed environments still build their worlds. Prints
episodes per second, milliseconds per planning step per component, and the ratio of total time
to pure panorama rendering time. ``--lockstep B`` runs B episodes at once
(:func:`~dgnav.agent.map_agent.run_episodes`), the planner deciding for all of them in one
batched forward; its planner time per step is then the batched forward's share. torch runs
with ``--threads`` threads, one by default, as in each ``dgnav eval`` worker.
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import torch

from dgnav.agent.map_agent import MapAgentConfig, run_episode, run_episodes
from dgnav.agent.policies import PlannerPolicy
from dgnav.data.store import Benchmark
from dgnav.mapping.topo_graph import TopoGraph
from dgnav.mapping.waypoints import WaypointPredictor, load_predictor
from dgnav.model.policy import DGNavPlanner, load_planner
from dgnav.model.view_encoder import ViewEncoder, load_view_encoder
from dgnav.sim.env import NavEnv

TIMES: dict[str, float] = defaultdict(float)


def timed(name, fn):
    def wrapper(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            TIMES[name] += time.perf_counter() - t0
    return wrapper


def load_or_init(path: Path, loader, fresh):
    return loader(path) if path.exists() else fresh()


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--profile", default="quick")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--planner", default="dgnav")
    parser.add_argument("--lockstep", type=int, default=1, help="episodes run at once, the planner batched")
    parser.add_argument("--threads", type=int, default=1,
                        help="torch threads (default 1: each `dgnav eval` worker runs with one)")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    base = Path("runs") / args.profile
    torch.manual_seed(0)
    bench = Benchmark(base / "benchmark")
    predictor = load_or_init(base / "waypoints" / "predictor.pt", load_predictor, lambda: WaypointPredictor().eval())
    encoder = load_or_init(base / "view_encoder" / "view_encoder.pt", load_view_encoder, lambda: ViewEncoder().eval())
    planner = load_or_init(base / "planners" / args.planner / "planner.pt", load_planner,
                           lambda: DGNavPlanner().eval())
    episodes = bench.episodes("R2R_CE", "val_unseen")[:args.episodes]
    scenes = bench.scenes(sorted({e.scene_id for e in episodes}))
    envs = [NavEnv(scenes) for _ in range(args.lockstep)]
    words = np.random.default_rng(0).normal(size=(30, 384)).astype(np.float32)
    warm_env = NavEnv(scenes)  # the warm-up: untimed, and its world is not reused
    run_episode(warm_env, episodes[0], predictor, PlannerPolicy(planner, encoder, words), MapAgentConfig(),
                np.random.default_rng(0))
    warm_env.close()
    for env in envs:
        env.observe = timed("render", env.observe)
        env.act = timed("control", env.act)
    predictor.candidates = timed("waypoints", predictor.candidates)
    original_update = TopoGraph.update
    TopoGraph.update = timed("graph", original_update)
    steps = 0
    t0 = time.perf_counter()
    if args.lockstep == 1:
        for k, e in enumerate(episodes):
            policy = PlannerPolicy(planner, encoder, words)
            policy.on_visit = timed("encode", policy.on_visit)
            policy.decide = timed("planner", policy.decide)
            rec = run_episode(envs[0], e, predictor, policy, MapAgentConfig(), np.random.default_rng(k))
            steps += rec.planning_steps
    else:
        jobs = []
        for k, e in enumerate(episodes):
            policy = PlannerPolicy(planner, encoder, words)
            policy.on_visit = timed("encode", policy.on_visit)
            jobs.append({"episode": e, "waypoints": predictor, "policy": policy, "rng": np.random.default_rng(k)})
        recs = run_episodes(envs, jobs, timed("planner", PlannerPolicy.decide_batch), MapAgentConfig())
        steps = sum(r.planning_steps for r in recs)
    total = time.perf_counter() - t0
    TopoGraph.update = original_update
    for env in envs:
        env.close()
    print(f"{len(episodes)} episodes (lock-step {args.lockstep}), {steps} planning steps in {total:.1f} s: "
          f"{len(episodes) / total:.3f} episodes/s, {1e3 * total / steps:.1f} ms per planning step")
    other = total - sum(TIMES.values())
    for name in ("render", "waypoints", "graph", "encode", "planner", "control"):
        print(f"  {name:<10} {1e3 * TIMES[name] / steps:8.2f} ms/step  ({100 * TIMES[name] / total:5.1f} %)")
    print(f"  {'other':<10} {1e3 * other / steps:8.2f} ms/step  ({100 * other / total:5.1f} %)")
    print(f"total / render time: {total / TIMES['render']:.2f}")


if __name__ == "__main__":
    main()
