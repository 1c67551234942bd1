"""The only converter between dgnav's floor frame and Habitat / VLN-CE episode coordinates.

dgnav (pybullet): floor plane (x, y) in metres, z up; a heading ``theta`` is measured
counter-clockwise from +x (see :mod:`dgnav.sim.conventions`).

Habitat / VLN-CE files: positions ``[x, y, z]`` with y up, so ``x_h = x``, ``y_h = height``,
``z_h = -y``; rotations are unit quaternions ``[x, y, z, w]``. An agent with yaw ``psi``
about +y has quaternion ``(0, sin(psi/2), 0, cos(psi/2))`` and faces ``-z`` rotated by
``psi``: forward = ``(-sin psi, 0, -cos psi)``, i.e. ``(-sin psi, cos psi)`` on our floor.
Hence ``theta = psi + pi/2``.
"""

from __future__ import annotations

import math

import numpy as np

from dgnav.sim.conventions import wrap_angle


def to_habitat_position(xy, height_m: float = 0.0) -> list[float]:
    """Floor point (x, y) -> Habitat position [x, height, -y]."""
    return [float(xy[0]), float(height_m), float(-xy[1])]


def from_habitat_position(position) -> tuple[float, float]:
    """Habitat position [x, height, z] -> floor point (x, -z)."""
    return (float(position[0]), float(-position[2]))


def from_habitat_path(path) -> np.ndarray:
    """Habitat positions (K, 3) -> floor points (K, 2)."""
    p = np.asarray(path, float).reshape(-1, 3)
    return np.stack([p[:, 0], -p[:, 2]], axis=1)


def to_habitat_path(points_xy, height_m: float = 0.0) -> list[list[float]]:
    return [to_habitat_position(p, height_m) for p in np.asarray(points_xy, float).reshape(-1, 2)]


def heading_to_quaternion(heading_rad: float) -> list[float]:
    """dgnav heading -> Habitat rotation quaternion [x, y, z, w] (a yaw about +y)."""
    psi = heading_rad - math.pi / 2
    return [0.0, math.sin(psi / 2), 0.0, math.cos(psi / 2)]


def quaternion_to_heading(quaternion) -> float:
    """Habitat rotation [x, y, z, w] -> dgnav heading in (-pi, pi].

    Uses the direction the rotated forward axis (-z) points in the floor plane, so a small
    tilt in the quaternion does not matter. The quaternion need not be exactly unit.
    """
    x, y, z, w = (float(v) for v in quaternion)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    # Third column of the rotation matrix, negated: R @ (0, 0, -1).
    fx = -(2 * (x * z + w * y))
    fz = -(1 - 2 * (x * x + y * y))
    return wrap_angle(math.atan2(-fz, fx))  # floor vector (fx, -fz)
