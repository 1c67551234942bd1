"""The shuffled-instruction control: every episode (or rollout) reads words written for another path.

Used by the evaluation's ``shuffle_instructions`` (SR with shuffled words), the speaker oracle's
shuffled yardstick and the teacher-agreement diagnostic (:mod:`dgnav.eval.agreement`).
"""

from __future__ import annotations

import numpy as np

from dgnav.errors import DatasetError


def shuffled_across_paths(trajectory_ids, rng: np.random.Generator) -> np.ndarray:
    """A permutation p with trajectory_ids[p[i]] != trajectory_ids[i] for every i (when possible):
    no episode keeps its own instruction or another instruction of the same path."""
    t = np.asarray([str(x) for x in trajectory_ids])
    n = len(t)
    perm = rng.permutation(n)
    for _ in range(20 * n):
        bad = np.flatnonzero(t[perm] == t)
        if bad.size == 0:
            return perm
        i, j = int(bad[0]), int(rng.integers(n))
        if t[perm[j]] != t[i] and t[perm[i]] != t[j]:
            perm[i], perm[j] = perm[j], perm[i]
    raise DatasetError("cannot shuffle instructions across paths: one path holds most episodes")
