"""Headless Open3D renders of a house seen from above, with a topological graph on it (Figs. 8, 9).

Open3D draws the 3D scene (floors in their room colours, walls, furniture, visited nodes as
blue spheres, ghost nodes as orange spheres, the current node in green) through the legacy
``Visualizer(visible=False)`` over Mesa EGL (environment.md), from a pinhole camera placed
``camera_height_m`` straight above the house centre. Because that camera is known exactly,
the image is placed on matplotlib axes in metres (at floor height), and the paths, graph edges
and edge weights are drawn over it there, with a legend.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from dgnav.errors import DgnavError
from dgnav.sim.occupancy import part_footprints
from dgnav.sim.scene_spec import SceneSpec

VISITED_RGB = (0.15, 0.35, 0.85)
GHOST_RGB = (1.0, 0.55, 0.0)
CURRENT_RGB = (0.1, 0.7, 0.2)


@dataclass(frozen=True)
class TopView:
    """A pinhole camera straight above (x0, y0) at ``height_m``, north up."""

    x0: float
    y0: float
    height_m: float
    focal_px: float
    width_px: int
    height_px: int

    @classmethod
    def of(cls, spec: SceneSpec, size_px: int = 640, height_m: float = 200.0, margin: float = 1.08) -> TopView:
        """High above, so objects 1.3 m up are drawn < 1 % off their floor position."""
        aspect = spec.depth_m / spec.width_m
        w = size_px if aspect <= 1 else int(round(size_px / aspect))
        h = int(round(w * aspect))
        focal = height_m * w / (spec.width_m * margin)
        return cls(spec.width_m / 2, spec.depth_m / 2, height_m, focal, w, h)

    def extent(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of the image at floor height, for ``imshow``."""
        cx, cy = self.width_px / 2 - 0.5, self.height_px / 2 - 0.5
        s = self.height_m / self.focal_px
        return (self.x0 - (cx + 0.5) * s, self.x0 + (self.width_px - cx - 0.5) * s,
                self.y0 - (self.height_px - cy - 0.5) * s, self.y0 + (cy + 0.5) * s)

    def parameters(self, o3d):
        params = o3d.camera.PinholeCameraParameters()
        params.intrinsic = o3d.camera.PinholeCameraIntrinsic(self.width_px, self.height_px, self.focal_px,
                                                             self.focal_px, self.width_px / 2 - 0.5,
                                                             self.height_px / 2 - 0.5)
        rot = np.array([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]])  # world -> camera: right, down, forward
        extrinsic = np.eye(4)
        extrinsic[:3, :3] = rot
        extrinsic[:3, 3] = -rot @ np.array([self.x0, self.y0, self.height_m])
        params.extrinsic = extrinsic
        return params


def _box(o3d, x0, y0, z0, x1, y1, z1, rgb):
    mesh = o3d.geometry.TriangleMesh.create_box(max(x1 - x0, 1e-3), max(y1 - y0, 1e-3), max(z1 - z0, 1e-3))
    mesh.translate((x0, y0, z0))
    mesh.paint_uniform_color(rgb)
    return mesh


def house_meshes(o3d, spec: SceneSpec, wall_height_m: float = 1.2) -> list:
    """Floors, walls (cut at ``wall_height_m`` so the rooms stay visible) and furniture."""
    meshes = [_box(o3d, r.rect.x0, r.rect.y0, -0.05, r.rect.x1, r.rect.y1, 0.0, r.floor_rgb) for r in spec.rooms]
    for wall in spec.walls:
        r = wall.rect
        rgb = (0.25, 0.25, 0.25) if wall.category == "wall" else (0.55, 0.35, 0.2)
        meshes.append(_box(o3d, r.x0, r.y0, 0.0, r.x1, r.y1, wall_height_m, rgb))
    for obj in spec.objects:
        for part, wx, wy, ex, ey in part_footprints(obj):
            top = min(part.center[2] + part.half_extents[2], wall_height_m)
            meshes.append(_box(o3d, wx - ex, wy - ey, max(part.center[2] - part.half_extents[2], 0.0),
                               wx + ex, wy + ey, top, part.rgb))
    return meshes


def node_meshes(o3d, snapshot: dict, radius_m: float = 0.16) -> list:
    """Spheres for the visited nodes, the ghosts and the current node of a graph snapshot."""
    meshes = []
    current = snapshot.get("current")
    nodes = [(p, CURRENT_RGB if i == current else VISITED_RGB) for i, p in enumerate(snapshot["visited"])]
    nodes += [(g["position"], GHOST_RGB) for g in snapshot["ghosts"]]
    for (x, y), rgb in nodes:
        s = o3d.geometry.TriangleMesh.create_sphere(radius_m, resolution=10)
        s.translate((x, y, 1.3))
        s.paint_uniform_color(rgb)
        meshes.append(s)
    return meshes


def render_top_view(meshes: list, view: TopView) -> np.ndarray:
    """(H, W, 3) float image of ``meshes`` from ``view``, rendered headless."""
    import open3d as o3d

    vis = o3d.visualization.Visualizer()
    if not vis.create_window(visible=False, width=view.width_px, height=view.height_px):
        raise DgnavError("Open3D could not open a headless window (is libEGL / Mesa installed? see environment.md)")
    try:
        for m in meshes:
            m.compute_vertex_normals()
            vis.add_geometry(m)
        ctl = vis.get_view_control()
        ctl.set_constant_z_near(1.0)
        ctl.set_constant_z_far(view.height_m * 2)
        ctl.convert_from_pinhole_camera_parameters(view.parameters(o3d), allow_arbitrary=True)
        opt = vis.get_render_option()
        opt.background_color = np.array([1.0, 1.0, 1.0])
        opt.light_on = True
        vis.poll_events()
        vis.update_renderer()
        img = np.asarray(vis.capture_screen_float_buffer(do_render=True)).copy()
    finally:
        vis.destroy_window()
    if img.std() < 1e-3:
        raise DgnavError("Open3D rendered a blank frame")
    return img


def draw_graph_on_house(ax, spec: SceneSpec, snapshot: dict | None, view: TopView, *, trajectory=None,
                        reference=None, edge_bias=None, title: str = "", legend: bool = True):
    """Render ``spec`` (and the snapshot's nodes) with Open3D onto ``ax`` in metres, then draw the
    visited-graph edges, ghost links, the agent's ``trajectory`` and the ``reference`` path.

    ``edge_bias``: the planner's fused bias E over [visited..., ghosts...] of the snapshot; the
    edges from the current node to every ghost are then drawn with width and colour by E. With
    ``legend`` the key goes right of the axes; either way the legend handles are returned."""
    import open3d as o3d

    meshes = house_meshes(o3d, spec) + (node_meshes(o3d, snapshot) if snapshot else [])
    ax.imshow(render_top_view(meshes, view), extent=view.extent(), origin="upper", interpolation="bilinear")
    handles = []
    if reference is not None:
        ref = np.asarray(reference, float)
        ax.plot(ref[:, 0], ref[:, 1], color=(0.85, 0.1, 0.5), lw=1.6, ls="--", zorder=3)
        handles.append(Line2D([], [], color=(0.85, 0.1, 0.5), ls="--", label="reference path"))
        ax.plot(*ref[-1], marker="*", ms=12, color=(0.85, 0.1, 0.1), zorder=6)
        handles.append(Line2D([], [], marker="*", ms=10, color=(0.85, 0.1, 0.1), ls="", label="goal"))
    if trajectory is not None:
        tr = np.asarray(trajectory, float)
        ax.plot(tr[:, 0], tr[:, 1], color="black", lw=1.4, zorder=4)
        ax.plot(*tr[0], marker="^", ms=8, color=CURRENT_RGB, zorder=6)
        handles += [Line2D([], [], color="black", label="agent trajectory"),
                    Line2D([], [], marker="^", ms=8, color=CURRENT_RGB, ls="", label="start")]
    if snapshot:
        vis_xy = np.asarray(snapshot["visited"], float).reshape(-1, 2)
        for a, b in snapshot["edges"]:
            ax.plot(*vis_xy[[a, b]].T, color=VISITED_RGB, lw=1.0, zorder=4)
        for g in snapshot["ghosts"]:
            for f in g["fronts"]:
                ax.plot(*np.array([vis_xy[f], g["position"]]).T, color=GHOST_RGB, lw=0.7, ls=":", zorder=4)
        if edge_bias is not None and snapshot.get("current") is not None:
            e = np.asarray(edge_bias, float)
            v, cur = len(vis_xy), snapshot["current"]
            row = e[cur, v:]
            if row.size:
                lo, hi = row.min(), row.max()
                for j, (g, w) in enumerate(zip(snapshot["ghosts"], row)):
                    x = 0.5 if hi - lo < 1e-9 else (w - lo) / (hi - lo)
                    ax.plot(*np.array([vis_xy[cur], g["position"]]).T, color=(0.6 * (1 - x), 0.0, 0.6 + 0.4 * x),
                            lw=0.4 + 2.0 * x, alpha=0.55, zorder=2.5)  # under the paths and nodes
                    if j in (int(np.argmax(row)), int(np.argmin(row))):  # label the extremes only
                        ax.annotate(f"E {w:+.2f}", g["position"], fontsize=7, color="black", zorder=7,
                                    xytext=(4, 4), textcoords="offset points")
                handles.append(Line2D([], [], color=(0.3, 0.0, 0.8), lw=2,
                                      label="fused edge bias E, current -> ghost"))
        handles += [Line2D([], [], marker="o", color=VISITED_RGB, ls="-", label=f"visited ({len(vis_xy)})"),
                    Line2D([], [], marker="o", color=GHOST_RGB, ls=":", label=f"ghost ({len(snapshot['ghosts'])})"),
                    Line2D([], [], marker="o", color=CURRENT_RGB, ls="", label="current node")]
    ax.set_xlim(-0.3, spec.width_m + 0.3)
    ax.set_ylim(-0.3, spec.depth_m + 0.3)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title, fontsize=9)
    if legend:
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, framealpha=0.85)
    return handles


def house_window(spec: SceneSpec, lo_xy, hi_xy, margin_m: float = 0.3) -> tuple[tuple, tuple]:
    """(xlim, ylim): the box [lo_xy, hi_xy] (m) shifted, not cut, to lie within the house (with
    ``margin_m``), so a zoomed panel shows house and no empty band; the house itself where it is smaller."""
    lims = []
    for lo, hi, size in ((lo_xy[0], hi_xy[0], spec.width_m), (lo_xy[1], hi_xy[1], spec.depth_m)):
        edge_lo, edge_hi, span = -margin_m, size + margin_m, hi - lo
        if span >= edge_hi - edge_lo:
            lims.append((edge_lo, edge_hi))
            continue
        start = min(max(lo, edge_lo), edge_hi - span)
        lims.append((start, start + span))
    return lims[0], lims[1]


def _figure_legend(fig: Figure, handles: list, columns: int) -> None:
    """One key for the whole figure, under the panels, readable at page size."""
    fig.legend(handles=handles, loc="lower center", ncol=columns, fontsize=9, frameon=False)


def draw_steps_figure(spec: SceneSpec, rows: dict[str, dict], steps: int = 3, size_px: int = 520,
                      half_m: float = 4.0) -> Figure:
    """Fig. 8: one row per traced run (e.g. fixed vs dynamic gamma), the graph after each of the
    first ``steps`` steps, each panel a square of 2 ``half_m`` around the agent kept inside the
    house; ``rows`` maps a label to :func:`dgnav.stages.trace_episode` output."""
    view = TopView.of(spec, size_px)
    fig = Figure(figsize=(3.6 * steps, 3.9 * len(rows) + 0.7))
    axes = np.asarray(fig.subplots(len(rows), steps, squeeze=False))
    handles = []
    for r, (label, trace) in enumerate(rows.items()):
        for k in range(steps):
            snap = trace["step_snapshots"][k] if k < len(trace["step_snapshots"]) else None
            title = f"{label}, step {k}\n" + (f"gamma {snap['gamma']:.2f} m, sigma {snap['sigma']:.2f} rad, "
                                               f"{len(snap['ghosts'])} ghosts" if snap else "(the episode had ended)")
            handles = draw_graph_on_house(axes[r, k], spec, snap, view, title=title, legend=False) or handles
            if snap:  # zoom on the agent's neighbourhood
                x, y = snap["position"]
                xlim, ylim = house_window(spec, (x - half_m, y - half_m), (x + half_m, y + half_m))
                axes[r, k].set_xlim(*xlim)
                axes[r, k].set_ylim(*ylim)
    _figure_legend(fig, [h for h in handles if not h.get_label().startswith(("visited (", "ghost ("))]
                   + _node_keys(), 3)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    return fig


def _node_keys() -> list:
    return [Line2D([], [], marker="o", color=VISITED_RGB, ls="-", label="visited node"),
            Line2D([], [], marker="o", color=GHOST_RGB, ls=":", label="ghost (unvisited waypoint)")]


def draw_trajectories_figure(spec: SceneSpec, rows: dict[str, dict], size_px: int = 720) -> Figure:
    """Fig. 9: one panel per traced run (e.g. geometry-only vs DGNav): the final graph, the
    trajectory, the reference path and the planner's fused edge bias at its last decision. All
    panels show the same part of the house: the box around every trajectory and the reference
    path (2 m margin), and the figure takes that box's shape."""
    view = TopView.of(spec, size_px)
    pts = np.concatenate([np.asarray(p, float) for t in rows.values() for p in (t["trajectory"], t["reference_path"])])
    xlim, ylim = house_window(spec, pts.min(0) - 2.0, pts.max(0) + 2.0)
    aspect = (ylim[1] - ylim[0]) / (xlim[1] - xlim[0])
    panel_w = 6.0
    fig = Figure(figsize=(panel_w * len(rows), min(panel_w * aspect, 9.0) + 1.6))
    axes = np.atleast_1d(fig.subplots(1, len(rows)))
    handles = []
    for ax, (label, trace) in zip(axes, rows.items()):
        last = trace["step_snapshots"][-1] if trace["step_snapshots"] else None
        m = trace["metrics"]
        got = draw_graph_on_house(ax, spec, last, view, trajectory=trace["trajectory"],
                                  reference=trace["reference_path"], edge_bias=last.get("edge_bias") if last else None,
                                  title=f"{label}\nSR {m['SR']:.0f}, NE {m['NE']:.2f} m, TL {m['TL']:.1f} m, "
                                        f"{trace['planning_steps']} planning steps, "
                                        f"{len(last['visited']) if last else 0} visited, "
                                        f"{len(last['ghosts']) if last else 0} ghosts", legend=False)
        handles = handles if len(handles) >= len(got) else got
        ax.set_xlim(*xlim)
        ax.set_ylim(*ylim)
    _figure_legend(fig, [h for h in handles if not h.get_label().startswith(("visited (", "ghost ("))]
                   + _node_keys(), 4)
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    return fig
