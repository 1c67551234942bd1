"""The navmesh's scalar segment check, steepest descent and corner cutting (issue 50) against the
vectorised originals they replaced, kept here as :class:`ReferenceNavMesh`: the same answers and
the same paths, bit for bit, on generated houses."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dgnav.errors import SceneError
from dgnav.sim.geodesics import path_length_m
from dgnav.sim.navmesh import NavMesh
from dgnav.sim.occupancy import Grid
from tests.conftest import built_house

_NEIGHBOURS = np.array([(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)])
_ENDPOINTS = np.array([0.0, 1.0])


class ReferenceNavMesh(NavMesh):
    """:class:`NavMesh` with the original numpy segment check, descent and corner cutting."""

    def segment_navigable(self, a_xy, b_xy) -> bool:
        ax, ay = float(a_xy[0]), float(a_xy[1])
        dx, dy = float(b_xy[0]) - ax, float(b_xy[1]) - ay
        g = self.grid
        ts = [_ENDPOINTS]
        for p, dp, origin in ((ax, dx, g.origin_x), (ay, dy, g.origin_y)):
            if abs(dp) > 1e-12:
                lo, hi = (p, p + dp) if dp > 0 else (p + dp, p)
                k = np.arange(math.ceil((lo - origin) / g.cell_m), math.floor((hi - origin) / g.cell_m) + 1)
                ts.append((origin + k * g.cell_m - p) / dp)
        t = np.concatenate(ts)
        np.clip(t, 0.0, 1.0, out=t)
        t.sort()
        t = t[np.concatenate(([True], t[1:] != t[:-1]))]
        mids = np.concatenate(([0.0], 0.5 * (t[:-1] + t[1:]), [1.0]))
        i = np.floor((ax + mids * dx - g.origin_x) / g.cell_m).astype(np.int64)
        j = np.floor((ay + mids * dy - g.origin_y) / g.cell_m).astype(np.int64)
        if i.min() < 0 or j.min() < 0 or i.max() >= g.nx or j.max() >= g.ny:
            return False
        return bool(self.navigable[i, j].all())

    def shortest_path(self, a_xy, b_xy) -> np.ndarray:
        a, b = np.asarray(a_xy, float), np.asarray(b_xy, float)
        if not (self.is_navigable(a) and self.is_navigable(b)):
            raise SceneError("path endpoint not navigable")
        if self.segment_navigable(a, b):
            return np.stack([a, b])
        if self.component_of(a) != self.component_of(b):
            raise SceneError("no path")
        field = self.distance_field(b)
        cells = [tuple(int(v) for v in self.grid.cell_of(a))]
        goal_cell = tuple(int(v) for v in self.grid.cell_of(b))
        for _ in range(self.grid.nx * self.grid.ny):
            if cells[-1] == goal_cell:
                break
            nb = np.array(cells[-1]) + _NEIGHBOURS
            nb = nb[self.grid.inside(nb[:, 0], nb[:, 1])]
            values = field[nb[:, 0], nb[:, 1]]
            k = int(np.argmin(values))
            if not values[k] < field[cells[-1]]:
                break
            cells.append((int(nb[k, 0]), int(nb[k, 1])))
        points = [a] + [self.grid.centers(*c) for c in cells[1:]] + [b]
        return np.stack(self._pull_taut(self._string_pull(points)))

    def _pull_taut(self, pts, passes: int = 40, tol_m: float = 1e-3):
        pts = list(pts)
        for _ in range(passes):
            before = path_length_m(np.stack(pts))
            out = [pts[0]]
            for k in range(1, len(pts) - 1):
                prev, v, nxt = out[-1], pts[k], pts[k + 1]
                lo, hi = 0.0, 1.0
                for _ in range(10):
                    mid = 0.5 * (lo + hi)
                    if self.segment_navigable(v + mid * (prev - v), v + mid * (nxt - v)):
                        lo = mid
                    else:
                        hi = mid
                if lo * min(np.linalg.norm(prev - v), np.linalg.norm(nxt - v)) < 0.5 * tol_m:
                    out.append(v)
                else:
                    out += [v + lo * (prev - v), v + lo * (nxt - v)]
            out.append(pts[-1])
            pts, k = out, 1
            while k < len(pts) - 1:
                if self.segment_navigable(pts[k - 1], pts[k + 1]):
                    del pts[k]
                else:
                    k += 1
            if before - path_length_m(np.stack(pts)) < tol_m:
                break
        return pts


def reference_of(nav: NavMesh) -> ReferenceNavMesh:
    return ReferenceNavMesh(nav.scene_id, nav.grid, nav.occupied, nav.agent_radius_m)


def probe_segments(nav: NavMesh, rng: np.random.Generator, n: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Segments of every kind the callers make: short and long, from navigable points and grid
    corners, axis-parallel, diagonal through cell corners, points, and some leaving the grid."""
    g = nav.grid
    lo, hi = np.array([g.origin_x, g.origin_y]), np.array([g.origin_x + g.nx * g.cell_m, g.origin_y + g.ny * g.cell_m])
    free = nav.sample_navigable(rng, n)
    out = []
    for k in range(n):
        a = free[k]
        kind = k % 7
        if kind == 0:
            b = a + rng.normal(0, 0.3, 2)
        elif kind == 1:
            b = free[(k + 1) % n]
        elif kind == 2:  # grid corners to grid corners
            a = lo + np.round((a - lo) / g.cell_m) * g.cell_m
            b = a + rng.integers(-30, 31, 2) * g.cell_m
        elif kind == 3:  # axis-parallel
            b = a + (np.array([rng.normal(0, 2), 0.0]) if k % 2 else np.array([0.0, rng.normal(0, 2)]))
        elif kind == 4:  # 45 degrees through cell corners
            a = lo + np.round((a - lo) / g.cell_m) * g.cell_m
            b = a + rng.integers(-40, 41) * g.cell_m * np.array([1.0, 1.0 if k % 2 else -1.0])
        elif kind == 5:
            b = a.copy()
        else:  # anywhere, possibly off the grid
            a, b = rng.uniform(lo - 0.5, hi + 0.5, (2, 2))
        out.append((a, b))
    return out


@pytest.mark.parametrize("seed", [0, 1])
def test_the_segment_check_answers_as_the_original(seed):
    _, nav, _ = built_house(seed)
    ref = reference_of(nav)
    segments = probe_segments(nav, np.random.default_rng(seed), 4000)
    got = [nav.segment_navigable(a, b) for a, b in segments]
    assert got == [ref.segment_navigable(a, b) for a, b in segments]
    assert 0.2 < np.mean(got) < 0.8  # both answers are well represented
    assert all(nav.segment_navigable(tuple(a), list(b)) == g for (a, b), g in zip(segments[:200], got))


def test_the_segment_check_on_a_hand_made_grid_after_the_mask_is_replaced():
    """A 5 x 5 grid of 1 m cells where only the centre cell is blocked; assigning ``navigable``
    rebuilds the check's tables."""
    occupied = np.zeros((5, 5), bool)
    occupied[2, 2] = True
    nav = NavMesh("grid", Grid(0.0, 0.0, 1.0, 5, 5), occupied, 0.0)
    nav.navigable = ~occupied
    ref = ReferenceNavMesh("grid", Grid(0.0, 0.0, 1.0, 5, 5), occupied, 0.0)
    ref.navigable = ~occupied
    rng = np.random.default_rng(0)
    corners = rng.integers(-1, 7, (3000, 2, 2)).astype(float)  # through cell corners and off the grid
    for a, b in list(corners) + list(rng.uniform(-0.5, 5.5, (3000, 2, 2))):
        assert nav.segment_navigable(a, b) == ref.segment_navigable(a, b)
    assert not nav.segment_navigable((0.5, 0.5), (4.5, 4.5)) and nav.segment_navigable((1.5, 2.5), (2.5, 3.5))
    # through the blocked cell's corner between two free cells: free (the quick rejection's sample
    # at that corner lies on grid lines, so it is not counted)
    assert nav.segment_navigable((1.5, 2.5), (2.5, 1.5)) and ref.segment_navigable((1.5, 2.5), (2.5, 1.5))


@pytest.mark.parametrize("seed", [0, 1])
def test_shortest_paths_are_the_originals_bit_for_bit(seed):
    _, nav, graph = built_house(seed)
    ref = reference_of(nav)
    rng = np.random.default_rng(10 + seed)
    starts = nav.sample_navigable(rng, 12)
    goals = np.concatenate([nav.sample_navigable(rng, 6), graph.nodes[rng.choice(len(graph.nodes), 6)]])
    bent = 0
    for a, b in zip(starts, goals):
        try:
            want = ref.shortest_path(a, b)
        except SceneError:
            with pytest.raises(SceneError):
                nav.shortest_path(a, b)
            continue
        got = nav.shortest_path(a, b)
        assert got.dtype == want.dtype and np.array_equal(got, want)
        bent += len(got) > 2
    assert bent >= 6  # most pairs need the descent and the corner cutting


def test_the_field_cache_keeps_its_size_and_clears():
    _, built, _ = built_house(0)
    nav = NavMesh(built.scene_id, built.grid, built.occupied, built.agent_radius_m, field_cache_size=3)
    assert nav.field_nbytes == 4 * nav.grid.nx * nav.grid.ny
    goals = nav.sample_navigable(np.random.default_rng(0), 5)
    first = nav.distance_field(goals[0]).copy()
    for g in goals[1:]:
        nav.distance_field(g)
    assert len(nav._fields) == 3
    nav.field_cache_size = 1
    nav.distance_field(goals[1])
    assert len(nav._fields) == 1
    nav.clear_fields()
    assert not nav._fields
    again = nav.distance_field(goals[0])
    assert again.dtype == np.float32 and np.array_equal(again, first)  # recomputed, the same values


@pytest.mark.parametrize("seed", [0, 1])
def test_a_narrow_band_field_is_the_full_field_up_to_its_reach(seed):
    """distance_field(goal, within_m) stops marching past within_m: the same values up to there, inf beyond;
    a cached band then serves the descents and distance queries it reaches with the full field's answers."""
    _, built, _ = built_house(seed)
    rng = np.random.default_rng(20 + seed)
    full_nav = NavMesh(built.scene_id, built.grid, built.occupied, built.agent_radius_m)
    band_nav = NavMesh(built.scene_id, built.grid, built.occupied, built.agent_radius_m)
    queried = 0
    for goal in built.sample_navigable(rng, 4):
        full = full_nav.distance_field(goal)
        band = band_nav.distance_field(goal, within_m=4.0)
        assert band.dtype == np.float32 and np.array_equal(band, np.where(full <= 4.0, full, np.float32(np.inf)))
        assert np.isinf(band[np.isfinite(full) & (full > 4.0)]).all() and (band <= 4.0).sum() > 100
        i, j = np.nonzero((full > 0.5) & (full < 4.0))
        for k in rng.choice(len(i), 5, replace=False):
            a = full_nav.grid.centers(i[k], j[k]) + rng.uniform(-0.02, 0.02, 2)
            if not full_nav.is_navigable(a):
                continue
            assert np.array_equal(band_nav.shortest_path(a, goal), full_nav.shortest_path(a, goal))
            assert band_nav.distance_to_goal(a, goal) == full_nav.distance_to_goal(a, goal)
            queried += 1
        key = tuple(int(v) for v in built.grid.cell_of(goal))
        assert band_nav._fields[key][1] == 4.0  # still the band
        far = built.grid.centers(*np.unravel_index(np.argmax(np.where(np.isfinite(full), full, -1)), full.shape))
        assert band_nav.distance_to_goal(far, goal) == full_nav.distance_to_goal(far, goal)  # beyond: marched fully
        assert math.isinf(band_nav._fields[key][1])
        assert np.array_equal(band_nav.distance_field(goal, within_m=2.0), np.where(full <= 2.0, full, np.inf))
        # a reach equal to a cell's float32 value keeps that cell, whichever way its float64 value rounded
        ii, jj = np.nonzero(full < 6.0)
        for cell in ((ii[k], jj[k]) for k in rng.choice(len(ii), 6, replace=False)):
            fresh = NavMesh(built.scene_id, built.grid, built.occupied, built.agent_radius_m)
            assert fresh.distance_field(goal, within_m=float(full[cell]))[cell] == full[cell]
    assert queried >= 10


@pytest.mark.parametrize("seed", [0, 1])
def test_a_prepared_field_answers_its_points_as_the_full_field(seed):
    """prepare_field marches nothing when every point sees the goal, else caches a band of twice the
    points' largest straight-line distance plus 1 m; the queries at those points get the full field's
    answers either way."""
    _, built, _ = built_house(seed)
    rng = np.random.default_rng(40 + seed)
    full_nav = NavMesh(built.scene_id, built.grid, built.occupied, built.agent_radius_m)
    banded = 0
    for goal in built.sample_navigable(rng, 3):
        full = full_nav.distance_field(goal)
        key = tuple(int(v) for v in built.grid.cell_of(goal))
        near = [p for p in built.sample_navigable(rng, 2000)  # within 2 m along the floor: inside any such band
                if 0.5 < np.linalg.norm(p - goal) and full[tuple(built.grid.cell_of(p))] < 2.0]
        seen = [p for p in near if full_nav.segment_navigable(p, goal)][:4]
        hidden = [p for p in near if not full_nav.segment_navigable(p, goal)][:1]
        assert len(seen) == 4
        nav = NavMesh(built.scene_id, built.grid, built.occupied, built.agent_radius_m)
        nav.prepare_field(goal, seen)
        assert key not in nav._fields  # each of them sees the goal: no query needs a field
        for p in seen:
            assert nav.distance_to_goal(p, goal) == full_nav.distance_to_goal(p, goal) == np.linalg.norm(p - goal)
            assert nav.geodesic_distance(p, goal) == full_nav.geodesic_distance(p, goal)
        assert key not in nav._fields
        if not hidden:
            continue
        nav.prepare_field(goal, seen + hidden)
        reach = nav._fields[key][1]
        assert reach == 2.0 * max(np.linalg.norm(np.array(seen + hidden) - goal, axis=1)) + 1.0
        for p in seen + hidden:
            assert nav.distance_to_goal(p, goal) == full_nav.distance_to_goal(p, goal)
            assert nav.geodesic_distance(p, goal) == full_nav.geodesic_distance(p, goal)
        assert nav._fields[key][1] == reach  # answered by the band
        banded += 1
    assert banded >= 1


def test_a_prepared_field_beyond_its_band_is_the_whole_field(room_with_wall):
    """A point 0.6 m from the goal through the wall but ~5 m around it: the band (2.2 m) misses it,
    so prepare_field marches the whole field, and the answers are the full field's."""
    goal, behind = (3.3, 0.5), (2.7, 0.5)
    nav, full_nav = (NavMesh.from_scene(room_with_wall, 0.1) for _ in range(2))
    nav.prepare_field(goal, [behind])
    key = tuple(int(v) for v in nav.grid.cell_of(np.array(goal)))
    assert math.isinf(nav._fields[key][1])
    assert nav.distance_to_goal(behind, goal) == full_nav.distance_to_goal(behind, goal) > 5.0
