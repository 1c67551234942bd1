"""Navigable space of a scene: occupancy grid, navigable mask, segment checks (geodesics:
:mod:`dgnav.sim.geodesics`).

The floor is rasterised into square cells (default 5 cm). A cell is occupied if the
footprint of a wall slab or object part that reaches below the agent's height overlaps it
(conservative rasterisation). A cell is navigable if the agent's disc (radius
``agent_radius_m``) centred anywhere in the cell touches no occupied cell
(:func:`dgnav.sim.occupancy.erode`), so navigable points never collide with the geometry.
"""

from __future__ import annotations

import math
from array import array
from collections import OrderedDict

import numpy as np

from dgnav.errors import ConfigError, SceneError
from dgnav.sim.geodesics import Geodesics
from dgnav.sim.occupancy import Grid, erode, label_components
from dgnav.sim.scene_spec import SceneSpec

_SAMPLES_PER_M = 2.0  # segment_navigable's quick rejection: points looked at per metre
_INSIDE = 1e-6  # ... counted only when farther than this (in cells, 50 nm) from every grid line


class NavMesh(Geodesics):
    """Occupancy, navigability and exact-on-the-grid geodesics (:class:`~dgnav.sim.geodesics.Geodesics`)
    for one scene."""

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

        Before the crossings are listed, points every ``1 / _SAMPLES_PER_M`` along the segment are
        looked at: one farther than ``_INSIDE`` (in cells) from every grid line lies inside a cell that
        the exact check inspects (the run of the segment through that cell has its midpoint inside it
        as well, each coordinate being monotone along the segment), so a blocked one answers False
        at once: most segments that cross a wall are settled there.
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
        n = int(math.hypot(dx, dy) * _SAMPLES_PER_M) + 1
        for k in range(n):  # quick rejection: a blocked cell at a point strictly inside it (docstring)
            u, w = (ax + (k + 0.5) / n * dx - ox) / c, (ay + (k + 0.5) / n * dy - oy) / c
            i, j = math.floor(u), math.floor(w)
            if (_INSIDE < u - i < 1.0 - _INSIDE and _INSIDE < w - j < 1.0 - _INSIDE
                    and not (0 <= i < nx and 0 <= j < ny and navigable[i * ny + j] == 1)):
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
