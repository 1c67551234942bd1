"""Frames, headings and the panorama view order: the one place that defines them.

Inside dgnav the floor plane is (x, y) in metres with z up (pybullet's frame, right-handed).

* A **heading** ``heading_rad`` is the angle of the agent's forward direction measured
  counter-clockwise from the +x axis; forward is ``(cos(heading), sin(heading))``.
  Headings are wrapped to ``(-pi, pi]`` by :func:`wrap_angle`.
* TURN_LEFT increases the heading, TURN_RIGHT decreases it.
* **Relative angles** (waypoint candidates, heatmap angle bins, view offsets) are measured
  counter-clockwise from the agent's heading: 0 is straight ahead, +pi/2 is to the left.
* A **panorama** has ``NUM_VIEWS = 12`` views, ``VIEW_SPACING_RAD = 30 deg`` apart. View ``k``
  looks at ``heading + k * 30 deg``: view 0 straight ahead, view 3 to the left, view 6 behind,
  view 9 to the right. Every view has a 90 deg horizontal field of view, square pixels, zero
  pitch, and the camera sits ``CAMERA_HEIGHT_M = 1.25`` m above the floor.

Episode files use Habitat's y-up frame instead; ``dgnav.data.coords`` is the only converter.
"""

from __future__ import annotations

import math

import numpy as np

NUM_VIEWS = 12
VIEW_SPACING_RAD = 2.0 * math.pi / NUM_VIEWS
VIEW_HFOV_DEG = 90.0
CAMERA_HEIGHT_M = 1.25


def wrap_angle(angle_rad):
    """Wrap an angle (or an array of angles) to ``(-pi, pi]``."""
    wrapped = np.pi - np.mod(np.pi - np.asarray(angle_rad, dtype=float), 2.0 * np.pi)
    return float(wrapped) if np.ndim(wrapped) == 0 else wrapped


def view_headings(heading_rad: float) -> np.ndarray:
    """Absolute headings (12,) of the panorama views of an agent facing ``heading_rad``."""
    return wrap_angle(heading_rad + VIEW_SPACING_RAD * np.arange(NUM_VIEWS))


def forward_vector(heading_rad: float) -> np.ndarray:
    """Unit vector (2,) of the agent's forward direction."""
    return np.array([math.cos(heading_rad), math.sin(heading_rad)])
