"""Frontier memory: the planner's first judgement of each ghost, pooled with its present one.

Off the route, the right move is mostly back to a ghost left on the map at an earlier decision,
and the trained planners rarely make it; there they also ignore the instruction
(docs/findings.md). The planner's scores when a ghost first appeared were given closer to the
route, where the planner does read the instruction. Frontier memory keeps them. At decision t
the planner gives p_t over STOP and the ghosts on the map; for a ghost g first on the map at
decision s(g) <= t,

    score_t(g)    = (1 - w) log p_t(g) + w log p_s(g)(g)
    score_t(STOP) = log p_t(STOP)

a weighted geometric pool of the two judgements, and the agent takes argmax score_t. w = 0 is
the planner alone; at the decision a ghost appears both terms are the same. This is our
addition to DGNav, not the paper's. It is in the spirit of FAST's backtracking (Ke et al., CVPR
2019), which keeps every frontier's score from when it was expanded and returns to the best one.

Environment side: numpy only. Ghost ids are never reused (:class:`~dgnav.mapping.topo_graph.TopoGraph`).
"""

from __future__ import annotations

import numpy as np

from dgnav.errors import ConfigError

_FLOOR = 1e-12  # probabilities below this count as this (log of a masked token)


class FrontierMemory:
    """One episode's first scores of its ghosts; ``pooled`` gives score_t (module doc)."""

    def __init__(self, weight: float):
        if not 0.0 <= weight <= 1.0:
            raise ConfigError(f"FrontierMemory: weight w must be in [0, 1], got {weight}")
        self.weight = float(weight)
        self.first_logp: dict[int, float] = {}  # ghost id -> log p_s(g)(g)

    def pooled(self, ghost_ids, stop_prob: float, ghost_probs) -> np.ndarray:
        """score_t over [STOP, ghosts in ``ghost_ids`` order] from this decision's probabilities;
        the ghosts not seen before are remembered with this decision's scores."""
        logp = np.log(np.maximum(np.asarray(ghost_probs, float), _FLOOR))  # (G,)
        for g, lp in zip(ghost_ids, logp):
            self.first_logp.setdefault(int(g), float(lp))
        first = np.array([self.first_logp[int(g)] for g in ghost_ids], float)
        return np.concatenate([[np.log(max(stop_prob, _FLOOR))], (1 - self.weight) * logp + self.weight * first])

    def choose(self, ghost_ids, stop_prob: float, ghost_probs) -> int:
        """The chosen ghost id, or -1 for STOP (ties go to STOP, then the earlier ghost)."""
        k = int(np.argmax(self.pooled(ghost_ids, stop_prob, ghost_probs)))
        return -1 if k == 0 else int(ghost_ids[k - 1])
