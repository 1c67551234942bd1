"""Navigable space of a scene: occupancy grid, navigable mask, geodesic distances, paths.

The floor is rasterised into square cells (default 5 cm). A cell is occupied if the
footprint of a wall slab or object part that reaches below the agent's height overlaps it
(conservative rasterisation). A cell is navigable if the agent's disc (radius
``agent_radius_m``) centred anywhere in the cell touches no occupied cell
(:func:`dgnav.sim.occupancy.erode`), so navigable points never collide with the geometry.

Geodesic distances solve the eikonal equation |grad d| = 1 on the navigable cells by fast
marching (scikit-fmm, second order) from the goal; cells the front never reaches (another
component) are unreachable and get ``inf``. When the straight segment between two points is
navigable the geodesic is their Euclidean distance, exactly.
"""

from __future__ import annotations

import math
from array import array
from collections import OrderedDict

import numpy as np
import skfmm

from dgnav.errors import ConfigError, SceneError
from dgnav.sim.occupancy import Grid, erode, label_components
from dgnav.sim.scene_spec import SceneSpec

_NEIGHBOURS = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))  # steepest descent's order


class NavMesh:
    """Occupancy, navigability and exact-on-the-grid geodesics for one scene."""

    def __init__(self, scene_id: str, grid: Grid, occupied: np.ndarray, agent_radius_m: float,
                 field_cache_size: int = 8):
        self.scene_id = scene_id
        self.grid = grid
        self.cell_m = grid.cell_m
        self.agent_radius_m = agent_radius_m
        self.occupied = occupied
        self.navigable = erode(~occupied, grid.cell_m, agent_radius_m)
        self.labels, self.num_components = label_components(self.navigable)
        self._fields: OrderedDict[tuple[int, int], tuple[np.ndarray, float]] = OrderedDict()  # -> (field, reach m)
        self.field_cache_size = field_cache_size  # distance fields kept (field_nbytes each), LRU

    @property
    def navigable(self) -> np.ndarray:
        """Navigable cells (nx, ny) bool. Assigning a new mask also rebuilds the lookup tables of
        :meth:`segment_navigable` (change it by assignment, not in place)."""
        return self._navigable

    @navigable.setter
    def navigable(self, mask: np.ndarray) -> None:
        self._navigable = np.asarray(mask, bool)
        self._navigable_bytes = self._navigable.tobytes()  # cell (i, j) at i * ny + j, 0 / 1
        blocked = np.zeros((self.grid.nx + 1, self.grid.ny + 1), np.intc)
        blocked[1:, 1:] = (~self._navigable).cumsum(0).cumsum(1)  # summed-area table of blocked cells
        self._blocked_sums = array("i", blocked.tobytes())

    @property
    def field_nbytes(self) -> int:
        """Bytes of one cached distance field (float32 over the grid)."""
        return 4 * self.grid.nx * self.grid.ny

    @classmethod
    def from_scene(cls, spec: SceneSpec, agent_radius_m: float = 0.1, cell_m: float = 0.05,
                   agent_height_m: float = 0.88) -> NavMesh:
        if not 0 < cell_m <= 0.05:
            raise ConfigError(f"NavMesh cell_m must be in (0, 0.05], got {cell_m}")
        if agent_radius_m <= 0:
            raise ConfigError(f"NavMesh agent_radius_m must be positive, got {agent_radius_m}")
        grid = Grid.covering(spec.bounds, cell_m)
        occupied = np.zeros(grid.shape, bool)
        for wall in spec.walls:
            if wall.z0_m < agent_height_m:
                grid.fill_rect(occupied, wall.rect)
        for obj in spec.objects:
            grid.fill_object(occupied, obj)
        return cls(spec.scene_id, grid, occupied, agent_radius_m)

    def with_margin(self, margin_m: float) -> NavMesh:
        """The same scene for an agent ``margin_m`` wider: the space a discrete-action agent
        (15 deg turns, no sliding) can follow a line through with room for heading error."""
        return NavMesh(self.scene_id, self.grid, self.occupied, self.agent_radius_m + margin_m,
                       self.field_cache_size)

    # --- point queries -----------------------------------------------------------------

    def _cells(self, xy) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        i, j = self.grid.cell_of(xy)
        inside = self.grid.inside(i, j)
        return np.where(inside, i, 0), np.where(inside, j, 0), inside

    def is_navigable(self, xy) -> bool:
        """True if the agent can stand at point ``xy`` (2,)."""
        return self._navigable_cell(xy) is not None

    def _navigable_cell(self, xy) -> tuple[int, int] | None:
        """The cell (i, j) of point ``xy`` (2,) if it is inside the grid and navigable, else None:
        :meth:`Grid.cell_of`'s arithmetic on Python floats, for the per-query paths."""
        g = self.grid
        i, j = math.floor((float(xy[0]) - g.origin_x) / g.cell_m), math.floor((float(xy[1]) - g.origin_y) / g.cell_m)
        return (i, j) if 0 <= i < g.nx and 0 <= j < g.ny and self._navigable_bytes[i * g.ny + j] == 1 else None

    def navigable_many(self, xy: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`is_navigable` over points (N, 2) -> (N,) bool."""
        i, j, inside = self._cells(xy)
        return inside & self.navigable[i, j]

    def segment_navigable(self, a_xy, b_xy) -> bool:
        """True if every cell the straight segment a-b passes through is navigable (exact).

        The cells are found from the parameters t in [0, 1] where the segment crosses grid lines: the
        midpoint between consecutive crossings lies inside exactly one crossed cell. Cell indices are
        monotone in t (every rounding step is), so the cells of the parameters in [s, u] lie in the box
        spanned by the cells at s and at u: a box with no blocked cell (summed-area table) settles a
        run of crossings at once, and only runs beside obstacles are checked cell by cell. Scalar
        arithmetic with the operations of the vectorised check it replaced (kept as the reference in
        tests/sim/test_navmesh_reference.py), which it answers identically: it is the inner loop of
        path finding, the controller and the metrics.
        """
        ax, ay = float(a_xy[0]), float(a_xy[1])
        dx, dy = float(b_xy[0]) - ax, float(b_xy[1]) - ay
        g = self.grid
        c, ox, oy, nx, ny, navigable = g.cell_m, g.origin_x, g.origin_y, g.nx, g.ny, self._navigable_bytes

        def cell(t: float) -> tuple[int, int]:
            return math.floor((ax + t * dx - ox) / c), math.floor((ay + t * dy - oy) / c)

        def clear(t: float) -> bool:  # the cell at t is inside the grid and navigable
            i, j = math.floor((ax + t * dx - ox) / c), math.floor((ay + t * dy - oy) / c)
            return 0 <= i < nx and 0 <= j < ny and navigable[i * ny + j] == 1

        if self._box_clear(cell(0.0), cell(1.0)):
            return True
        if not (clear(0.0) and clear(1.0)):
            return False
        ts = [0.0, 1.0]
        for p, dp, origin in ((ax, dx, ox), (ay, dy, oy)):
            if abs(dp) > 1e-12:
                lo, hi = (p, p + dp) if dp > 0 else (p + dp, p)
                ts += [(origin + k * c - p) / dp
                       for k in range(math.ceil((lo - origin) / c), math.floor((hi - origin) / c) + 1)]
        ts = sorted([0.0 if t < 0.0 else 1.0 if t > 1.0 else t for t in ts])
        t = ts[:1] + [v for u, v in zip(ts, ts[1:]) if v != u]  # distinct crossings, sorted
        runs = [(0, len(t) - 1)]  # runs (p, q) of the midpoints between t[k] and t[k + 1], p <= k < q
        while runs:
            p, q = runs.pop()
            if q - p <= 8:
                for k in range(p, q):
                    if not clear(0.5 * (t[k] + t[k + 1])):
                        return False
            elif not self._box_clear(cell(t[p]), cell(t[q])):
                r = (p + q) // 2
                runs += [(r, q), (p, r)]
        return True

    def _box_clear(self, a: tuple[int, int], b: tuple[int, int]) -> bool:
        """True if the box of cells with corners a and b (any order) lies inside the grid and holds
        no blocked cell."""
        (i0, j0), (i1, j1) = a, b
        i0, i1 = (i0, i1) if i0 <= i1 else (i1, i0)
        j0, j1 = (j0, j1) if j0 <= j1 else (j1, j0)
        if i0 < 0 or j0 < 0 or i1 >= self.grid.nx or j1 >= self.grid.ny:
            return False
        s, w = self._blocked_sums, self.grid.ny + 1
        return s[(i1 + 1) * w + j1 + 1] - s[i0 * w + j1 + 1] - s[(i1 + 1) * w + j0] + s[i0 * w + j0] == 0

    def component_of(self, xy) -> int:
        """Label (>= 1) of the navigable component containing ``xy``, 0 if not navigable."""
        i, j, inside = self._cells(np.asarray(xy, float).reshape(1, 2))
        return int(self.labels[i[0], j[0]]) if inside[0] else 0

    def sample_navigable(self, rng: np.random.Generator, n: int = 1) -> np.ndarray:
        """``n`` navigable cell centres (n, 2), uniform over navigable cells."""
        cells = np.flatnonzero(self.navigable)
        if cells.size == 0:
            raise SceneError(f"scene {self.scene_id}: no navigable cell")
        i, j = np.unravel_index(rng.choice(cells, size=n), self.grid.shape)
        return self.grid.centers(i, j)

    # --- geodesics ---------------------------------------------------------------------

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
        if not self.is_navigable(goal):
            raise SceneError(f"scene {self.scene_id}: goal {goal.tolist()} is not navigable")
        i, j = self.grid.cell_of(goal)
        key = (int(i), int(j))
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

    def _march(self, key: tuple[int, int], narrow_m: float | None = None) -> np.ndarray:
        """Fast marching from goal cell ``key`` (float32 (nx, ny), inf where unreachable); with
        ``narrow_m``, stopped once past that distance and inf beyond it."""
        gx, gy = self.grid.centers(*key)
        xs = self.grid.origin_x + (np.arange(self.grid.nx) + 0.5) * self.cell_m
        ys = self.grid.origin_y + (np.arange(self.grid.ny) + 0.5) * self.cell_m
        r0 = self.cell_m  # zero contour: a circle of one cell around the goal cell centre
        phi = np.hypot(xs[:, None] - gx, ys[None, :] - gy) - r0
        try:
            dist = skfmm.distance(np.ma.MaskedArray(phi, ~self.navigable), dx=self.cell_m,
                                  **({} if narrow_m is None else {"narrow": narrow_m}))
            field = np.ma.filled(dist.astype(np.float64) + r0, np.inf)
        except ValueError:  # an isolated single cell: no front to march
            field = np.full(self.grid.shape, np.inf)
            field[key] = 0.0
        field[~self.navigable] = np.inf
        field = field.astype(np.float32)
        if narrow_m is not None:  # the band holds every cell up to narrow_m + r0: cut at narrow_m in float32, as
            field[field > narrow_m] = np.inf  # callers compare (a value just over it in float64 may round to it)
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

    def snap(self, xy, max_dist_m: float = 0.5) -> np.ndarray | None:
        """The navigable cell centre nearest ``xy`` within ``max_dist_m``, or None."""
        r = int(math.ceil(max_dist_m / self.cell_m))
        i0, j0 = (int(v) for v in self.grid.cell_of(np.asarray(xy, float)))
        i = np.arange(max(i0 - r, 0), min(i0 + r + 1, self.grid.nx))
        j = np.arange(max(j0 - r, 0), min(j0 + r + 1, self.grid.ny))
        if i.size == 0 or j.size == 0:
            return None
        ii, jj = np.meshgrid(i, j, indexing="ij")
        ok = self.navigable[ii, jj]
        if not ok.any():
            return None
        centres = self.grid.centers(ii[ok], jj[ok])
        d = np.linalg.norm(centres - np.asarray(xy, float), axis=1)
        k = int(np.argmin(d))
        return centres[k] if d[k] <= max_dist_m else None


def path_length_m(points: np.ndarray) -> float:
    """Length of a polyline (K, 2) in metres."""
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())
