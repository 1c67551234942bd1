"""Rasterising scene geometry into 2D occupancy grids (shared by navmesh and furnishing).

A :class:`Grid` maps cell (i, j) to the square whose centre is
``origin + ((i + 0.5) * cell_m, (j + 0.5) * cell_m)``; axis 0 is x, axis 1 is y.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from dgnav.sim.scene_spec import Rect, SceneObject


@dataclass(frozen=True)
class Grid:
    origin_x: float
    origin_y: float
    cell_m: float
    nx: int
    ny: int

    @classmethod
    def covering(cls, rect: Rect, cell_m: float) -> Grid:
        nx = int(math.ceil(rect.width_m / cell_m - 1e-9))
        ny = int(math.ceil(rect.depth_m / cell_m - 1e-9))
        return cls(rect.x0, rect.y0, cell_m, nx, ny)

    @property
    def shape(self) -> tuple[int, int]:
        return (self.nx, self.ny)

    def cell_of(self, xy) -> tuple[np.ndarray, np.ndarray]:
        """Cell indices (i, j) of points ``xy`` (..., 2); may lie outside the grid."""
        xy = np.asarray(xy, dtype=float)
        i = np.floor((xy[..., 0] - self.origin_x) / self.cell_m).astype(np.int64)
        j = np.floor((xy[..., 1] - self.origin_y) / self.cell_m).astype(np.int64)
        return i, j

    def inside(self, i, j) -> np.ndarray:
        return (i >= 0) & (i < self.nx) & (j >= 0) & (j < self.ny)

    def centers(self, i, j) -> np.ndarray:
        """World coordinates (..., 2) of cell centres."""
        x = self.origin_x + (np.asarray(i) + 0.5) * self.cell_m
        y = self.origin_y + (np.asarray(j) + 0.5) * self.cell_m
        return np.stack([x, y], axis=-1)

    def _span(self, lo: float, hi: float, origin: float, n: int) -> slice:
        """Cells whose extent overlaps the open interval (lo, hi)."""
        a = int(math.floor((lo - origin) / self.cell_m + 1e-9))
        b = int(math.ceil((hi - origin) / self.cell_m - 1e-9))
        return slice(max(a, 0), min(max(b, 0), n))

    def fill_rect(self, mask: np.ndarray, rect: Rect, value: bool = True) -> None:
        """Set every cell whose square overlaps the interior of ``rect``."""
        mask[self._span(rect.x0, rect.x1, self.origin_x, self.nx),
             self._span(rect.y0, rect.y1, self.origin_y, self.ny)] = value

    def fill_object(self, mask: np.ndarray, obj: SceneObject) -> None:
        """Set every cell whose square may overlap the footprint of a part of ``obj``.

        Conservative: the footprint lies inside the union of the cells set (exact for boxes
        turned by multiples of 90 degrees, a slight over-cover otherwise).
        """
        c, s = math.cos(obj.yaw_rad), math.sin(obj.yaw_rad)
        grow = 0.5 * self.cell_m * (abs(c) + abs(s))  # a cell's half-width along a part axis
        for part, wx, wy, ex, ey in part_footprints(obj):
            hx, hy, _ = part.half_extents
            si = self._span(wx - ex - grow, wx + ex + grow, self.origin_x, self.nx)
            sj = self._span(wy - ey - grow, wy + ey + grow, self.origin_y, self.ny)
            if si.start >= si.stop or sj.start >= sj.stop:
                continue
            px = self.origin_x + (np.arange(si.start, si.stop) + 0.5) * self.cell_m - wx
            py = self.origin_y + (np.arange(sj.start, sj.stop) + 0.5) * self.cell_m - wy
            dx, dy = np.meshgrid(px, py, indexing="ij")
            if part.shape == "box":
                lx, ly = c * dx + s * dy, -s * dx + c * dy  # world offset -> part frame
                hit = (np.abs(lx) < hx + grow - 1e-9) & (np.abs(ly) < hy + grow - 1e-9)
            else:
                reach = hx + math.sqrt(0.5) * self.cell_m  # disc grown by a cell's half-diagonal
                hit = dx * dx + dy * dy < reach * reach
            mask[si, sj] |= hit


def part_footprints(obj: SceneObject):
    """Yield (part, world x, world y, half width, half depth of its world-frame AABB)."""
    c, s = abs(math.cos(obj.yaw_rad)), abs(math.sin(obj.yaw_rad))
    for part, (wx, wy, _) in obj.world_parts():
        hx, hy, _ = part.half_extents
        if part.shape == "box":
            yield part, wx, wy, c * hx + s * hy, s * hx + c * hy
        else:
            yield part, wx, wy, hx, hx


def object_aabb(obj: SceneObject) -> Rect:
    """World-frame axis-aligned bounding box of an object's footprint."""
    xs, ys = [], []
    for _, wx, wy, ex, ey in part_footprints(obj):
        xs += [wx - ex, wx + ex]
        ys += [wy - ey, wy + ey]
    return Rect(min(xs), min(ys), max(xs), max(ys))


def erode(free: np.ndarray, cell_m: float, radius_m: float) -> np.ndarray:
    """Cells where a disc of ``radius_m`` centred *anywhere in the cell* touches no occupied cell.

    Occupied cells cover the geometry (see :meth:`Grid.fill_object`), so this is a guarantee:
    the distance between cell centres must be at least ``radius_m + sqrt(2) * cell_m`` (half a
    cell diagonal for the point's offset in its cell, half for the occupied cell's extent).
    """
    clearance_m = ndimage.distance_transform_edt(free) * cell_m
    return clearance_m >= radius_m + math.sqrt(2.0) * cell_m - 1e-9


def label_components(mask: np.ndarray) -> tuple[np.ndarray, int]:
    """4-connected components of ``mask`` (labels start at 1; 0 is background)."""
    return ndimage.label(mask)
