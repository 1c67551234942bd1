"""Probe: does hiding the bodies outside a view's frustum leave TinyRenderer's images unchanged, and is it faster?

TinyRenderer processes every triangle of the scene in every view. A body whose axis-aligned box
lies wholly outside one side plane of the view frustum covers no pixel, so hiding it (alpha 0,
which TinyRenderer skips) should give the same image. This script renders panoramas at random
navigation-graph nodes of a few houses twice, with all bodies and with the culled set, and
compares rgb, depth, category and instance bit for bit, and times both.

Run: .venv/bin/python experiments/frustum_cull.py [--bench runs/quick/benchmark] [--houses 3] [--panoramas 30]

Measured (2026-12-24, quick train houses 0-2, 30 panoramas each): 0 of 4320 view channels differ,
with 23-34 % of the links shown a view; but a panorama took 58.3 / 69.9 / 39.0 ms in full against
55.6 / 57.2 / 45.1 ms culled. Per view (house 0, this script's Culler timed part by part): the
render itself 3.33 ms culled against 3.65 ms with everything shown, but the frustum test costs
0.24 ms and the ~69 alpha changes 0.33 ms, so nothing is gained. TinyRenderer's per-view cost is
mostly rasterising what is in view (16 and 32 px views take the same 1.85 ms, 64 px 4.0 ms), which
no frustum test removes. Not in the core.
"""
from __future__ import annotations

import argparse
import math
import time

import numpy as np
import pybullet as p

from dgnav.data.store import Benchmark
from dgnav.sim.world import World

MARGIN_M = 0.05


def body_boxes(world: World):
    """(uid, link, lo (3,), hi (3,)) for every rendered link of the world, from the scene spec."""
    spec, out = world.spec, []
    uid = 0
    w, d, top = spec.width_m, spec.depth_m, spec.wall_height_m
    out.append((uid, -1, (0, 0, top), (w, d, top + 0.1)))
    uid += 1
    for room in spec.rooms:
        r = room.rect
        out.append((uid, -1, (r.center[0] - r.width_m / 2, r.center[1] - r.depth_m / 2, -0.003),
                    (r.center[0] + r.width_m / 2, r.center[1] + r.depth_m / 2, 0.0)))
        uid += 1
    for wall in spec.walls:
        r = wall.rect
        out.append((uid, -1, (r.center[0] - r.width_m / 2, r.center[1] - r.depth_m / 2, wall.z0_m),
                    (r.center[0] + r.width_m / 2, r.center[1] + r.depth_m / 2, wall.z1_m)))
        uid += 1
    for obj in spec.objects:
        c, s = abs(math.cos(obj.yaw_rad)), abs(math.sin(obj.yaw_rad))
        for link, (part, centre) in enumerate(obj.world_parts()):
            hx, hy, hz = part.half_extents
            if part.shape == "box":
                ex, ey = c * hx + s * hy, s * hx + c * hy
            else:
                ex = ey = max(hx, hy)
            out.append((uid, link, (centre[0] - ex, centre[1] - ey, centre[2] - hz),
                        (centre[0] + ex, centre[1] + ey, centre[2] + hz)))
        uid += 1
    return out


class Culler:
    def __init__(self, world: World):
        self.world = world
        boxes = body_boxes(world)
        cid = world.client
        self.links = [(u, link) for u, link, *_ in boxes]
        self.rgba = {}
        for u in sorted({u for u, _ in self.links}):
            for row in p.getVisualShapeData(u, physicsClientId=cid):
                self.rgba[(row[0], row[1])] = list(row[7])
        lo = np.array([b[2] for b in boxes]) - MARGIN_M
        hi = np.array([b[3] for b in boxes]) + MARGIN_M
        corners = np.stack([np.where(np.array(m, bool), hi, lo) for m in np.ndindex(2, 2, 2)], 1)  # (B, 8, 3)
        self.corners = corners
        self.shown = np.ones(len(boxes), bool)

    def visible(self, xy, heading):
        eye = np.array([xy[0], xy[1], self.world.config.camera_height_m])
        q = self.corners - eye  # (B, 8, 3)
        f = np.array([math.cos(heading), math.sin(heading), 0.0])
        r = np.array([math.sin(heading), -math.cos(heading), 0.0])
        z, x, y = q @ f, q @ r, q[..., 2]
        near = self.world.config.near_m
        out = (x > z).all(1) | (-x > z).all(1) | (y > z).all(1) | (-y > z).all(1) | (z < near).all(1)
        return ~out

    def show(self, mask):
        cid = self.world.client
        for k in np.flatnonzero(mask != self.shown):
            u, link = self.links[k]
            rgba = self.rgba[(u, link)] if mask[k] else self.rgba[(u, link)][:3] + [0.0]
            p.changeVisualShape(u, link, rgbaColor=rgba, physicsClientId=cid)
        self.shown = mask.copy()

    def render_panorama(self, xy, heading):
        from dgnav.sim import conventions
        views = []
        for h in conventions.view_headings(heading):
            self.show(self.visible(xy, h))
            views.append(self.world.render_views(xy, [h]))
        return views


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bench", default="runs/quick/benchmark")
    ap.add_argument("--houses", type=int, default=3)
    ap.add_argument("--panoramas", type=int, default=30)
    a = ap.parse_args()
    b = Benchmark(a.bench)
    sids = b.scene_ids("train")[:a.houses]
    for sid in sids:
        spec = b.scene(sid)
        nodes = b.navgraph(sid).nodes
        rng = np.random.default_rng(0)
        pts = nodes[rng.choice(len(nodes), a.panoramas)]
        heads = rng.uniform(-math.pi, math.pi, a.panoramas)
        with World(spec) as w:
            t = time.perf_counter()
            ref = [w.render_panorama(xy, h) for xy, h in zip(pts, heads)]
            t_full = time.perf_counter() - t
        with World(spec) as w:
            c = Culler(w)
            t = time.perf_counter()
            got = [c.render_panorama(xy, h) for xy, h in zip(pts, heads)]
            t_cull = time.perf_counter() - t
            shown = np.mean([c.visible(xy, h).mean() for xy, h in zip(pts, heads)])
        bad = 0
        for r, g in zip(ref, got):
            for k, v in enumerate(g):
                for name in ("rgb", "depth", "category", "instance"):
                    if not np.array_equal(getattr(r, name)[k], getattr(v, name)[0]):
                        bad += 1
        print(f"{sid}: {len(c.links)} links, {shown:.0%} shown a view; full {t_full / a.panoramas * 1000:.1f} ms, "
              f"culled {t_cull / a.panoramas * 1000:.1f} ms a panorama; mismatching view channels {bad} "
              f"of {4 * 12 * a.panoramas}")


if __name__ == "__main__":
    main()
