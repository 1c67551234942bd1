"""Which sub-instruction an agent should follow next, from where it stands on the reference path.

The generator (:mod:`dgnav.data.instructions`) knows, for each clause of an instruction, where
along the reference path its event happens (``SubInstruction.at_m``: the door crossed, the turn
made, the landmark passed, the stop). An agent at ``progress_m`` metres along the path (its
position projected on the path, :func:`along_path_m`) follows the first clause whose event is
still ahead of it: ``current = min{k : at_m_k >= progress_m - tolerance_m}`` (the last clause, the
stop, once every event lies behind). This is the label of the planner's sub-instruction pointer
(``PlannerConfig.sub_instruction_pointer``), in the spirit of fine-grained R2R's sub-instruction
annotations.
"""

from __future__ import annotations

import numpy as np


def _nearest_on_path(path_xy, point_xy):
    """(segment index k, fraction t along it, the nearest point, segment lengths) of the polyline
    ``path_xy`` (K >= 2, 2) nearest ``point_xy``."""
    path = np.asarray(path_xy, float).reshape(-1, 2)
    p = np.asarray(point_xy, float)
    a, seg = path[:-1], np.diff(path, axis=0)  # (K-1, 2)
    seg_len2 = (seg ** 2).sum(1)
    t = np.clip(((p - a) * seg).sum(1) / np.maximum(seg_len2, 1e-12), 0.0, 1.0)  # (K-1,) along each segment
    nearest = a + t[:, None] * seg
    k = int(np.argmin(((nearest - p) ** 2).sum(1)))
    return k, t[k], nearest[k], np.sqrt(seg_len2)


def along_path_m(path_xy, point_xy) -> float:
    """Metres along the polyline ``path_xy`` (K, 2) to its point nearest ``point_xy``."""
    if len(np.asarray(path_xy).reshape(-1, 2)) == 1:
        return 0.0
    k, t, _, seg_len = _nearest_on_path(path_xy, point_xy)
    return float(np.concatenate([[0.0], np.cumsum(seg_len)])[k] + t * seg_len[k])


def distance_to_path_m(path_xy, point_xy) -> float:
    """Metres from ``point_xy`` to the polyline ``path_xy`` (K, 2)."""
    path = np.asarray(path_xy, float).reshape(-1, 2)
    nearest = path[0] if len(path) == 1 else _nearest_on_path(path, point_xy)[2]
    return float(np.linalg.norm(np.asarray(point_xy, float) - nearest))


def current_sub_instruction(at_m, progress_m: float, tolerance_m: float = 0.25) -> int:
    """Index of the first sub-instruction whose event is still ahead (see the module doc)."""
    at = np.asarray(at_m, float)
    if at.size == 0:
        raise ValueError("current_sub_instruction: an instruction with no sub-instructions")
    ahead = np.flatnonzero(at >= progress_m - tolerance_m)
    return int(ahead[0]) if ahead.size else int(at.size - 1)
