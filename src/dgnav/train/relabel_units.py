"""Relabelled steps as training units: one-step rollouts, packed.

:func:`with_relabelled` turns the steps :func:`dgnav.train.relabel.relabel_goals` made into
one-step rollouts beside Stage A's and packs them into training units
(:class:`~dgnav.train.step_samples.StepSamples` batches whole units).
"""

from __future__ import annotations

import numpy as np

from dgnav.errors import ConfigError
from dgnav.model.batch import StepRecord
from dgnav.train.relabel import RelabelledStep

PACK = 8  # relabelled steps per training unit (a Stage A rollout holds ~9 steps)


def with_relabelled(rollouts: list[dict], steps: list[RelabelledStep], share: float | list[float],
                    seed: int = 0) -> tuple[list[dict], list[list[int]]]:
    """``rollouts`` followed by a share of ``steps`` as one-step rollouts (each with its own
    instruction, its new label and a prefix of its source rollout's panoramas, ``views_of`` naming
    the source), and the training units: each rollout alone, then the relabelled steps in random
    packs of up to :data:`PACK`. Which steps (each with probability ``share``: one for all, or one
    per step) and the packs depend on ``seed`` alone."""
    share = np.asarray(share, float)
    if ((share < 0) | (share > 1)).any():
        raise ConfigError(f"relabel share must be in [0, 1], got {sorted(set(share.ravel().tolist()))}")
    share = np.broadcast_to(share, (len(steps),))
    keep = np.random.default_rng(seed + 1).random(len(steps)) < share
    new = []
    first = len(rollouts)
    for n, s in enumerate(s for s, k in zip(steps, keep) if k):
        src = rollouts[s.rollout]
        rec = src["records"][s.step]
        new.append({"episode_id": f"{src['episode_id']}#relabel{n}", "instructions": [s.text],
                    "views": src["views"][:rec.num_visited], "views_of": s.rollout, "progress_m": [s.progress_m],
                    "goal_xy": s.goal_xy,
                    "records": [StepRecord(rec.num_visited, list(rec.ghost_ids), rec.ghost_sources, rec.pos_features,
                                           rec.dist_m, s.label, rec.position_xy, rec.heading_rad)]})
    order = np.random.default_rng(seed).permutation(np.arange(first, first + len(new))).tolist()
    packed = [order[k:k + PACK] for k in range(0, len(order), PACK)]
    return rollouts + new, [[i] for i in range(first)] + packed
