"""Waypoint heatmaps: ground truth next to the prediction, in polar form (angle x distance)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from dgnav.mapping.heatmap import HeatmapConfig, circular_nms


def draw_heatmaps(true_heat: np.ndarray, pred_heat: np.ndarray, config: HeatmapConfig | None = None,
                  threshold: float | None = None) -> Figure:
    """Two polar panels (ground truth, prediction) with the NMS candidates of each as dots.

    Angles are counter-clockwise from the agent's heading (up = straight ahead)."""
    c = config or HeatmapConfig()
    fig = Figure(figsize=(7, 3.6))
    theta = np.arange(c.angle_bins + 1) * c.angle_step_rad - c.angle_step_rad / 2
    radius = np.arange(c.distance_bins + 1) * c.distance_step_m + c.distance_step_m / 2
    for k, (heat, name, thr) in enumerate(((true_heat, "ground truth", c.peak / 2), (pred_heat, "predicted",
                                                                                     threshold))):
        ax = fig.add_subplot(1, 2, k + 1, projection="polar")
        ax.set_theta_zero_location("N")
        mesh = ax.pcolormesh(theta, radius, np.asarray(heat, float).T, cmap="magma", vmin=0, vmax=c.peak,
                             shading="flat")
        peaks = circular_nms(heat, c, thr)
        if peaks:
            a, d = c.bin_to_polar([p[0] for p in peaks], [p[1] for p in peaks])
            ax.scatter(a, d, s=30, c="cyan", edgecolors="black", label="NMS candidates")
            ax.legend(fontsize=6, loc="lower left", bbox_to_anchor=(-0.1, -0.15))
        ax.set_title(name, fontsize=9)
        ax.set_yticks([1, 2, 3])
        ax.set_yticklabels(["1 m", "2 m", "3 m"], fontsize=6, color="white")
        ax.set_rlabel_position(157.5)  # distance labels in the back-left sector, clear of the angle labels
        ax.tick_params(labelsize=6)
        fig.colorbar(mesh, ax=ax, shrink=0.6, pad=0.1).set_label("heat", fontsize=7)
    fig.tight_layout()
    return fig
