"""Does the planner's first judgement of a ghost remember the way back? Read from shadow records.

The teacher-shadow notes of a planner evaluation (:mod:`dgnav.eval.regret`) hold, at every
decision, the planner's probability of STOP and of each ghost (``policy_p``).
:func:`backtrack_ranks` reads them on the planner's own states: off the route, where the teacher
goes back to an earlier ghost g*, how the planner ranks g* now, and how it ranked g* at the
decision where g* first appeared.

Routes are the planner's own, as in :func:`~dgnav.eval.regret.regret_by_step`: "on route" while
each earlier decision agreed with the teacher. Environment side: no torch.
"""

from __future__ import annotations

import numpy as np

from dgnav.errors import DatasetError
from dgnav.eval.regret import shadow_notes, target_kind


def _policy_p(record: dict, step: dict) -> dict[str, float]:
    if "policy_p" not in step:
        raise DatasetError(f"episode {record.get('episode_id')}: its shadow notes have no policy_p "
                           f"(evaluate a planner with teacher_shadow=True)")
    return step["policy_p"]


def _rank(probs: dict[str, float], ghost: int) -> int:
    """1-based rank of ``ghost`` among the ghosts in ``probs`` by probability (ties counted against it)."""
    mine = probs[str(ghost)]
    return 1 + sum(p >= mine for g, p in probs.items() if g not in ("-1", str(ghost)))


def backtrack_ranks(records: list[dict]) -> dict:
    """Over the off-route decisions where the teacher goes back to an earlier ghost g*: their
    number, the share (%) where g* is the planner's top ghost now, the share where it was the
    planner's second at g*'s first decision (never its first there when the planner chose: it
    would have taken g*), and the median rank of g* and median number of ghosts, now and then."""
    now, then, ghosts_now, ghosts_then = [], [], [], []
    for rec in records:
        on_route, previous, first_p = True, None, {}  # ghost id -> policy_p of its first decision
        for step in shadow_notes(rec):
            p = _policy_p(rec, step)
            for g in p:
                first_p.setdefault(g, p)
            teacher = step["teacher"]
            if not on_route and target_kind(step, previous, teacher) == "earlier ghost":
                now.append(_rank(p, teacher))
                then.append(_rank(first_p[str(teacher)], teacher))
                ghosts_now.append(len(p) - 1)
                ghosts_then.append(len(first_p[str(teacher)]) - 1)
            on_route &= step["choice"] == teacher
            previous = step
    n = len(now)
    return {"steps": n,
            "top_now": 100.0 * float(np.mean(np.array(now) == 1)) if n else None,
            "second_then": 100.0 * float(np.mean(np.array(then) == 2)) if n else None,
            "median_rank_now": float(np.median(now)) if n else None,
            "median_rank_then": float(np.median(then)) if n else None,
            "median_ghosts_now": float(np.median(ghosts_now)) if n else None,
            "median_ghosts_then": float(np.median(ghosts_then)) if n else None}

