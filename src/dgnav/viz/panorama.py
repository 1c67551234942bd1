"""Panorama strips: RGB, depth and semantics of the 12 views, in view order."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from dgnav.sim import semantics


def draw_panorama(views, max_depth_m: float = 10.0):
    """Figure with one column per view and rows RGB / depth / semantic category."""
    n = len(views.rgb)
    fig = Figure(figsize=(1.6 * n, 5.2))  # no pyplot: the caller's backend is left alone
    axes = fig.subplots(3, n, squeeze=False)
    for k in range(n):
        rel = math.degrees(views.headings_rad[k] - views.headings_rad[0]) % 360
        axes[0, k].imshow(views.rgb[k])
        axes[0, k].set_title(f"view {k}\n+{rel:.0f} deg", fontsize=7)
        axes[1, k].imshow(np.minimum(views.depth[k], max_depth_m), cmap="viridis", vmin=0, vmax=max_depth_m)
        axes[2, k].imshow(views.category[k], cmap="tab20", vmin=0, vmax=len(semantics.CATEGORIES) - 1,
                          interpolation="nearest")
        for row in axes[:, k]:
            row.set_xticks([])
            row.set_yticks([])
    for row, name in zip(axes[:, 0], ("rgb", f"depth (0-{max_depth_m:g} m)", "category")):
        row.set_ylabel(name, fontsize=7)
    fig.tight_layout()
    return fig


def save_panorama_png(views, path, **kwargs) -> None:
    fig = draw_panorama(views, **kwargs)
    fig.savefig(path, dpi=110)
