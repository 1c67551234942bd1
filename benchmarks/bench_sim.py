"""Simulator benchmark: panorama rendering vs bare getCameraImage, env steps, house building.

Run: .venv/bin/python benchmarks/bench_sim.py [--seed 7] [--poses 20] [--rounds 5]

Prints, for 64 / 128 / 224 px, the time of ``World.render_panorama`` next to the time of the
same number (12) of bare ``pybullet.getCameraImage`` calls with the same matrices, measured
in interleaved rounds on the same poses, and their ratio (median over rounds). Then
low-level env steps per second without rendering, and house generation, navmesh and
navigation-graph build times.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from dgnav.sim import conventions
from dgnav.sim.env import EnvConfig, NavEnv
from dgnav.sim.floorplan import generate_house
from dgnav.sim.navgraph import build_navgraph
from dgnav.sim.navmesh import NavMesh
from dgnav.sim.world import World, WorldConfig


def bench_render(spec, poses, resolution_px: int, rounds: int):
    world = World(spec, WorldConfig(resolution_px=resolution_px))
    matrices = [[world.view_matrix(xy, h) for h in conventions.view_headings(heading)]
                for xy, heading in poses]

    def bare():  # the bare pybullet call, same arguments as World uses
        for views in matrices:
            for vm in views:
                world.camera_image(vm)

    def panoramas():
        for xy, heading in poses:
            world.render_panorama(xy, heading)

    bare(), panoramas()  # warm up
    t_bare, t_pano = [], []
    for k in range(rounds):  # interleaved, alternating which goes first
        for name in (("bare", "pano") if k % 2 == 0 else ("pano", "bare")):
            t0 = time.perf_counter()
            bare() if name == "bare" else panoramas()
            (t_bare if name == "bare" else t_pano).append((time.perf_counter() - t0) / len(poses))
    world.close()
    ratios = [a / b for a, b in zip(t_pano, t_bare)]
    return statistics.median(t_pano), statistics.median(t_bare), statistics.median(ratios)


def bench_env_steps(spec, n_steps: int = 20000) -> float:
    env = NavEnv(spec, EnvConfig(max_steps=10**9))
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = rng.choice([1, 1, 2, 3], size=n_steps)
    t0 = time.perf_counter()
    for a in actions:
        env.act(a)
    elapsed = time.perf_counter() - t0
    env.close()
    return n_steps / elapsed


def bench_build(seeds):
    gen, nav, graph = [], [], []
    for seed in seeds:
        t0 = time.perf_counter()
        spec = generate_house(seed)
        t1 = time.perf_counter()
        mesh = NavMesh.from_scene(spec)
        t2 = time.perf_counter()
        build_navgraph(spec, mesh)
        t3 = time.perf_counter()
        gen.append(t1 - t0)
        nav.append(t2 - t1)
        graph.append(t3 - t2)
    return statistics.mean(gen), statistics.mean(nav), statistics.mean(graph)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--poses", type=int, default=20)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--build-seeds", type=int, default=20)
    args = parser.parse_args()

    spec = generate_house(args.seed)
    mesh = NavMesh.from_scene(spec)
    rng = np.random.default_rng(0)
    poses = [(xy, float(rng.uniform(-np.pi, np.pi))) for xy in mesh.sample_navigable(rng, args.poses)]
    n_bodies = len(spec.walls) + len(spec.objects) + len(spec.rooms) + 2
    print(f"scene {spec.scene_id}: {spec.width_m} x {spec.depth_m} m, {len(spec.walls)} wall slabs, "
          f"{len(spec.objects)} objects, ~{n_bodies} bodies; {args.poses} poses x {args.rounds} rounds")
    print(f"{'resolution':>10} | {'panorama ms':>11} | {'12 bare calls ms':>16} | {'ratio':>6}")
    for px in (64, 128, 224):
        pano, bare, ratio = bench_render(spec, poses, px, args.rounds)
        print(f"{px:>8}px | {pano * 1e3:11.2f} | {bare * 1e3:16.2f} | {ratio:6.3f}")
    print(f"low-level env steps per second (no rendering): {bench_env_steps(spec):,.0f}")
    gen, nav, graph = bench_build(range(args.build_seeds))
    print(f"over {args.build_seeds} seeds: generate_house {gen * 1e3:.0f} ms, NavMesh.from_scene "
          f"{nav * 1e3:.0f} ms, build_navgraph {graph * 1e3:.0f} ms (means)")


if __name__ == "__main__":
    main()
