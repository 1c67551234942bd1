"""Top-down matplotlib drawing of a house: rooms, walls, doors, furniture, navigation graph."""

from __future__ import annotations

import textwrap

import matplotlib.patches as mpatches
import numpy as np
from matplotlib.figure import Figure

from dgnav.sim.occupancy import part_footprints
from dgnav.sim.scene_spec import SceneSpec


def draw_house(spec: SceneSpec, ax=None, navgraph=None, navmesh=None, labels: bool = True,
               route: np.ndarray | None = None, instruction: str | None = None):
    """Draw ``spec`` from above on ``ax`` (a new figure if None) and return the axes.

    ``navgraph`` (a :class:`dgnav.sim.navgraph.NavGraph`) adds nodes and edges; ``navmesh``
    shades non-navigable space; ``route`` (K, 2) draws a path from start to goal, and
    ``instruction`` (its episode's words) is printed under the title.
    """
    if ax is None:
        scale = 10.0 / max(spec.width_m, spec.depth_m)
        fig = Figure(figsize=(spec.width_m * scale + 1.5, spec.depth_m * scale + 0.5))  # no pyplot
        ax = fig.subplots()
    for room in spec.rooms:
        r = room.rect
        ax.add_patch(mpatches.Rectangle((r.x0, r.y0), r.width_m, r.depth_m, color=room.floor_rgb,
                                        alpha=0.55, lw=0, zorder=0))
    if labels:
        for room in spec.rooms:
            if room.room_type != "hallway":
                ax.text(*room.rect.center, room.room_type, ha="center", va="center", fontsize=7,
                        color="0.15", zorder=5)
    if navmesh is not None:
        g = navmesh.grid
        extent = (g.origin_x, g.origin_x + g.nx * g.cell_m, g.origin_y, g.origin_y + g.ny * g.cell_m)
        shade = np.where(navmesh.navigable.T, np.nan, 1.0)
        ax.imshow(shade, origin="lower", extent=extent, cmap="Greys", vmin=0, vmax=3, alpha=0.5,
                  zorder=1, interpolation="nearest")
    for wall in spec.walls:
        r = wall.rect
        color = "0.15" if wall.category == "wall" else (0.55, 0.35, 0.2)
        ax.add_patch(mpatches.Rectangle((r.x0, r.y0), r.width_m, r.depth_m, color=color, lw=0, zorder=2))
    for door in spec.doors:
        marker = "s" if door.kind == "door" else "D"
        ax.plot(*door.center, marker=marker, ms=3, color=(0.9, 0.5, 0.1), zorder=4)
    for obj in spec.objects:
        for part, wx, wy, ex, ey in part_footprints(obj):
            if part.shape == "box":
                patch = mpatches.Rectangle((wx - ex, wy - ey), 2 * ex, 2 * ey, color=part.rgb,
                                           ec="0.2", lw=0.3)
            else:
                patch = mpatches.Circle((wx, wy), ex, color=part.rgb, ec="0.2", lw=0.3)
            patch.set_zorder(3)
            ax.add_patch(patch)
    for junction in spec.junctions:
        ax.text(*junction.position, junction.kind, ha="center", va="center", fontsize=7,
                color=(0.6, 0.0, 0.0), zorder=6, fontweight="bold")
    if navgraph is not None:
        for a, b in navgraph.edges:
            (x0, y0), (x1, y1) = navgraph.nodes[a], navgraph.nodes[b]
            ax.plot([x0, x1], [y0, y1], color=(0.1, 0.4, 0.9), lw=0.5, alpha=0.6, zorder=4)
        ax.scatter(navgraph.nodes[:, 0], navgraph.nodes[:, 1], s=4, color=(0.1, 0.3, 0.8), zorder=5)
    if route is not None:
        ax.plot(route[:, 0], route[:, 1], color=(0.85, 0.1, 0.5), lw=1.5, zorder=7)
        ax.plot(*route[0], marker="^", ms=8, color=(0.1, 0.6, 0.1), zorder=8, label="start")
        ax.plot(*route[-1], marker="*", ms=11, color=(0.85, 0.1, 0.1), zorder=8, label="goal")
        ax.legend(loc="upper right", fontsize=7)
    ax.set_xlim(-0.3, spec.width_m + 0.3)
    ax.set_ylim(-0.3, spec.depth_m + 0.3)
    ax.set_aspect("equal")
    title = f"{spec.scene_id}  ({spec.width_m:.1f} x {spec.depth_m:.1f} m)"
    if instruction:
        title += "\n" + textwrap.fill(f'"{instruction}"', 110)
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    return ax


def save_house_png(spec: SceneSpec, path, **kwargs) -> None:
    """Draw ``spec`` (see :func:`draw_house`) and write it to ``path`` as a PNG."""
    ax = draw_house(spec, **kwargs)
    ax.figure.tight_layout()
    ax.figure.savefig(path, dpi=130)
