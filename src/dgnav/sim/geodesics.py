"""Geodesics on a navmesh's cells: fast-marching distance fields, shortest paths, taut polylines.

Geodesic distances solve the eikonal equation |grad d| = 1 on the navigable cells by fast
marching (scikit-fmm, second order) from the goal; cells the front never reaches (another
component) are unreachable and get ``inf``. When the straight segment between two points is
navigable the geodesic is their Euclidean distance, exactly. Fields are cached per goal cell with
the distance they reach (a narrow band or the whole house).

:class:`Geodesics` is the part of :class:`~dgnav.sim.navmesh.NavMesh` that answers these
queries; it uses the navmesh's grid, navigable mask, components, segment check and field cache
(``_fields``, ``field_cache_size``).
"""

from __future__ import annotations

import math

import numpy as np
import skfmm

from dgnav.errors import SceneError

_CROP_FACTOR, _CROP_PAD_M = 1.25, 1.0  # a narrow band's march box: this times its reach, plus this
_NEIGHBOURS = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))  # steepest descent's order


class Geodesics:
    """Distance fields, geodesic distances and shortest paths of a :class:`~dgnav.sim.navmesh.NavMesh`."""

    def distance_field(self, goal_xy, within_m: float | None = None) -> np.ndarray:
        """Geodesic distance (nx, ny) float32 from every cell to ``goal_xy``; inf if unreachable.

        ``within_m``: only the cells up to that distance, the others inf, from a narrow-band march
        that stops there: its values are the full field's own (fast marching accepts cells in
        increasing distance, and a cell's value depends only on nearer ones), at a fraction of the
        cost when ``within_m`` is small beside the house (quick profile: 12 m of 32, ~2.5x faster).
        Cached per goal cell with the distance it reaches: the last ``field_cache_size`` used are
        kept (:attr:`field_nbytes` each); a cached field serves every request it reaches.
        """
        goal = np.asarray(goal_xy, float)
        key = self._navigable_cell(goal)
        if key is None:
            raise SceneError(f"scene {self.scene_id}: goal {goal.tolist()} is not navigable")
        need = math.inf if within_m is None else float(within_m)
        field, reach = self._fields.get(key, (None, -1.0))
        if reach < need:
            field, reach = self._march(key, within_m), need
        self._fields[key] = (field, reach)
        self._fields.move_to_end(key)
        while len(self._fields) > max(self.field_cache_size, 1):
            self._fields.popitem(last=False)
        return field if reach == need else np.where(field <= need, field, np.float32(np.inf))

    def _field_reaching(self, goal_xy, xy) -> np.ndarray:
        """A distance field to ``goal_xy`` exact at ``xy`` and at every cell nearer the goal (both
        navigable): the cached one when it reaches ``xy`` (a narrow band is enough for a descent
        from there), else the full field."""
        key, cell = self._navigable_cell(goal_xy), self._navigable_cell(xy)
        field, reach = self._fields.get(key, (None, -1.0))
        if field is None or cell is None or not field.item(cell) <= reach:
            return self.distance_field(goal_xy)
        self._fields.move_to_end(key)  # a hit, as in distance_field
        return field

    def prepare_field(self, goal_xy, points_xy) -> None:
        """Cache a distance field to ``goal_xy`` that answers every later query at ``points_xy`` (P, 2)
        (:meth:`distance_to_goal` there, :meth:`shortest_path` from there) with the full field's
        values: a narrow band of twice their largest straight-line distance plus 1 m, which reaches
        most of an evaluation's final positions at a fraction of the cost (quick val_unseen: 17 ms
        against 26 ms an episode), or the whole field when a point lies beyond that band; nothing
        when every point sees the goal (those queries need no field)."""
        goal, points = np.asarray(goal_xy, float), np.asarray(points_xy, float).reshape(-1, 2)
        if self._navigable_cell(goal) is None:
            return  # the queries themselves answer inf or raise
        if all(self.segment_navigable(p, goal) for p in points):
            return  # every query is answered by its line of sight, without a field
        band_m = 2.0 * float(np.linalg.norm(points - goal, axis=1).max(initial=0.0)) + 1.0
        field = self.distance_field(goal, within_m=band_m)
        cells = [c for c in map(self._navigable_cell, points) if c is not None]
        if not all(field.item(c) <= band_m for c in cells):
            self.distance_field(goal)

    def _march(self, key: tuple[int, int], narrow_m: float | None = None) -> np.ndarray:
        """Fast marching from goal cell ``key`` (float32 (nx, ny), inf where unreachable); with
        ``narrow_m``, stopped once past that distance and inf beyond it.

        A narrow band is marched on the box of cells within ``_CROP_FACTOR * narrow_m + _CROP_PAD_M``
        of the goal only: the front never gets near that box's edge (a geodesic is no shorter than
        the straight line), and the solver's set-up is then the box's, not the house's (12 quick
        houses, bands of 1-20 m: 12.9 against 17.6 ms on average). The values are the same (the heap
        meets the same cells in the same order: a box keeps the grid's row-major order), as they were
        on those 864 bands, bit for bit.
        """
        g, r0 = self.grid, self.cell_m  # zero contour: a circle of one cell around the goal cell centre
        if narrow_m is None:
            box = (slice(0, g.nx), slice(0, g.ny))
        else:
            r = math.ceil((_CROP_FACTOR * narrow_m + _CROP_PAD_M) / self.cell_m)
            box = (slice(max(key[0] - r, 0), min(key[0] + r + 1, g.nx)),
                   slice(max(key[1] - r, 0), min(key[1] + r + 1, g.ny)))
        gx, gy = g.centers(*key)
        xs = (g.origin_x + (np.arange(g.nx) + 0.5) * self.cell_m)[box[0]]
        ys = (g.origin_y + (np.arange(g.ny) + 0.5) * self.cell_m)[box[1]]
        navigable = self.navigable[box]
        phi = np.hypot(xs[:, None] - gx, ys[None, :] - gy) - r0
        try:
            dist = skfmm.distance(np.ma.MaskedArray(phi, ~navigable), dx=self.cell_m,
                                  **({} if narrow_m is None else {"narrow": narrow_m}))
            part = np.ma.filled(dist, np.inf).astype(np.float64, copy=False)
            part += r0  # inf stays inf
        except ValueError:  # an isolated single cell: no front to march
            part = np.full(navigable.shape, np.inf)
            part[key[0] - box[0].start, key[1] - box[1].start] = 0.0
        part[~navigable] = np.inf
        part = part.astype(np.float32)
        if narrow_m is None:
            return part
        part[part > narrow_m] = np.inf  # the band holds every cell up to narrow_m + r0: cut at narrow_m in
        field = np.full(g.shape, np.inf, np.float32)  # float32, as callers compare (a value just over it in
        field[box] = part  # float64 may round to it)
        return field

    def clear_fields(self) -> None:
        """Drop every cached distance field."""
        self._fields.clear()

    def geodesic_distance(self, a_xy, b_xy) -> float:
        """Shortest navigable path length from a to b in metres; ``math.inf`` if none.

        Exact when the straight segment is navigable; otherwise the length of the taut path
        of :meth:`shortest_path` (an upper bound within a few millimetres of the shortest path
        through the navigable cells). ``inf`` also when either point is not navigable.
        For many queries to one goal, :meth:`distance_field` is much faster (fast marching,
        within about 1-3 % of this).
        """
        try:
            return path_length_m(self.shortest_path(a_xy, b_xy))
        except SceneError:  # an endpoint is not navigable, or b is not reachable from a
            return math.inf

    def distance_to_goal(self, xy, goal_xy) -> float:
        """Fast geodesic estimate for many queries to one goal: exact (Euclidean) with a clear
        line of sight, else the fast-marching field (within about 1-3 %); inf if unreachable."""
        a, goal = np.asarray(xy, float), np.asarray(goal_xy, float)
        cell, goal_cell = self._navigable_cell(a), self._navigable_cell(goal)
        if cell is None or goal_cell is None:
            return math.inf
        if self.segment_navigable(a, goal):
            return float(np.linalg.norm(goal - a))
        field = self._field_reaching(goal, a)
        g = self.grid
        centre = np.array([g.origin_x + (cell[0] + 0.5) * g.cell_m, g.origin_y + (cell[1] + 0.5) * g.cell_m])
        return float(field.item(cell)) + float(np.linalg.norm(a - centre))

    def shortest_path(self, a_xy, b_xy) -> np.ndarray:
        """Waypoints (K, 2) of a shortest path from a to b, first a and last b.

        The route follows steepest descent on the fast-marching field; the polyline is then
        pulled taut (vertices dropped and slid towards the chord while the segments stay
        navigable), so consecutive waypoints are joined by navigable straight segments and
        every bend touches an obstacle. Raises :class:`SceneError` if b is not reachable.
        """
        a, b = np.asarray(a_xy, float), np.asarray(b_xy, float)
        if not (self.is_navigable(a) and self.is_navigable(b)):
            raise SceneError(f"scene {self.scene_id}: path endpoint not navigable "
                             f"(start {a.tolist()}, goal {b.tolist()})")
        if self.segment_navigable(a, b):
            return np.stack([a, b])
        if self.component_of(a) != self.component_of(b):
            raise SceneError(f"scene {self.scene_id}: no path from {a.tolist()} to {b.tolist()}")
        field = self._field_reaching(b, a)  # the descent from a only visits cells nearer b
        cells = [tuple(int(v) for v in self.grid.cell_of(a))]
        goal_cell = tuple(int(v) for v in self.grid.cell_of(b))
        for _ in range(self.grid.nx * self.grid.ny):
            if cells[-1] == goal_cell:
                break
            step = self._steepest_neighbour(field, cells[-1])
            if step is None:
                break  # at the bottom of the field: the goal's cell neighbourhood
            cells.append(step)
        i, j = (np.array([c[k] for c in cells[1:]], np.int64) for k in (0, 1))
        points = [a] + list(self.grid.centers(i, j)) + [b]
        return np.stack(self._pull_taut(self._string_pull(points)))

    def _steepest_neighbour(self, field: np.ndarray, cell: tuple[int, int]) -> tuple[int, int] | None:
        """The neighbour of ``cell`` (8-connected, inside the grid) with the lowest ``field`` value, the
        first in ``_NEIGHBOURS`` order among equals, if it is lower than the cell's own; else None."""
        i, j = cell
        best, best_value = None, math.inf
        for di, dj in _NEIGHBOURS:
            p, q = i + di, j + dj
            if 0 <= p < self.grid.nx and 0 <= q < self.grid.ny:
                value = field.item(p, q)
                if best is None or value < best_value:
                    best, best_value = (p, q), value
        return best if best is not None and best_value < field.item(i, j) else None

    def _string_pull(self, points: list[np.ndarray]) -> list[np.ndarray]:
        """Keep only the points where the line of sight from the last kept point breaks."""
        out, anchor, k = [points[0]], 0, 1
        while k < len(points) - 1:
            if not self.segment_navigable(points[anchor], points[k + 1]):
                out.append(points[k])
                anchor = k
            k += 1
        out.append(points[-1])
        return out

    def _pull_taut(self, pts: list[np.ndarray], passes: int = 40, tol_m: float = 1e-3) -> list[np.ndarray]:
        """Shorten a polyline with navigable segments until every bend touches an obstacle.

        Each pass cuts every corner as deeply as the free space allows (vertex v between p and
        n becomes u on [p, v] and w on [v, n] with the segment u-w navigable), then drops
        vertices whose neighbours see each other. Lengths only decrease. A corner whose three
        points a later pass meets again is not cut again: its depth is remembered.
        """
        pts = list(pts)
        depths: dict[tuple[float, ...], float] = {}  # (prev, v, next) coordinates -> cut depth
        for _ in range(passes):
            before = path_length_m(np.stack(pts))
            out = [pts[0]]
            for k in range(1, len(pts) - 1):
                prev, v, nxt = out[-1], pts[k], pts[k + 1]
                vx, vy = float(v[0]), float(v[1])
                corner = (float(prev[0]), float(prev[1]), vx, vy, float(nxt[0]), float(nxt[1]))
                lo = depths.get(corner)
                if lo is None:
                    ux, uy, wx, wy = corner[0] - vx, corner[1] - vy, corner[4] - vx, corner[5] - vy
                    lo, hi = 0.0, 1.0
                    for _ in range(10):  # deepest cut u = v + t (prev - v), w = v + t (nxt - v), in scalars
                        mid = 0.5 * (lo + hi)
                        if self.segment_navigable((vx + mid * ux, vy + mid * uy), (vx + mid * wx, vy + mid * wy)):
                            lo = mid
                        else:
                            hi = mid
                    depths[corner] = lo
                if lo * min(np.linalg.norm(prev - v), np.linalg.norm(nxt - v)) < 0.5 * tol_m:
                    out.append(v)
                else:
                    out += [v + lo * (prev - v), v + lo * (nxt - v)]
            out.append(pts[-1])
            pts, k = out, 1
            while k < len(pts) - 1:  # drop vertices whose neighbours see each other
                if self.segment_navigable(pts[k - 1], pts[k + 1]):
                    del pts[k]
                else:
                    k += 1
            if before - path_length_m(np.stack(pts)) < tol_m:
                break
        return pts


def path_length_m(points: np.ndarray) -> float:
    """Length of a polyline (K, 2) in metres."""
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())
