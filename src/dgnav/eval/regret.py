"""On-policy regret: where a policy's route departs from the geodesic teacher's.

:class:`TeacherShadow` wraps any policy of the map agent. At every planning step it asks the
:class:`~dgnav.agent.teacher.GeodesicTeacher` (true geodesics, never shown to the policy) what
it would do on the policy's own map, and notes each ghost's geodesic distance to the goal
d(g), the distance from here d(here), the policy's choice and the teacher's (and, for the
planner, its probability of STOP and of each ghost, ``policy_p``). The evaluation
runner stores these notes in each episode's record (``EvalConfig.teacher_shadow``), and
:func:`regret_by_step` summarises them per planning step:

    agreement  = [choice == teacher's choice]                  (STOP == STOP counts)
    regret_m   = d(choice) - min_g d(g)                        (steps where both move)
    closer     = [d(choice) < d(here)]                         (steps where the policy moves)

Agreement is also split by the route so far: "on route" steps are those whose every earlier
decision agreed with the teacher (the state an off-policy check on teacher rollouts sees),
"off route" steps come after a disagreement (states the policy led itself into: recovery).
:func:`agreement_by_target` splits it further by what the teacher picks: a ghost seen first
from here, a ghost left on the map at an earlier step (going back), or STOP.

With ``take_over=K`` the shadow also *executes* the teacher's choice at the first K decisions
(the notes keep the policy's own): a what-if that prices the first moves (how much SR a policy
would gain if its first K decisions were right). With ``mix_p=q`` it executes the teacher's choice
at each decision with probability q (drawn from its own ``rng``), so that at least a share q of
the executed decisions are the teacher's: a what-if that prices per-step agreement in SR.

A regret of 0 is the teacher's move; the teacher's own ``regret_m`` is 0 at every step. This
module is environment side: no torch.
"""

from __future__ import annotations

import math

import numpy as np

from dgnav.agent.teacher import GeodesicTeacher
from dgnav.errors import DatasetError

BIG_REGRET_M = 2.0  # a move this much longer (geodesically) than the best ghost's loses the route


class TeacherShadow:
    """``policy``, with the teacher's view of each of its decisions kept in ``steps``; the teacher's
    choice is executed instead of the policy's at the first ``take_over`` decisions, and at any
    other one with probability ``mix_p`` (``rng``: a numpy Generator, needed with it)."""

    def __init__(self, policy, teacher: GeodesicTeacher, take_over: int = 0, mix_p: float = 0.0, rng=None):
        if mix_p and rng is None:
            raise ValueError("TeacherShadow: mix_p needs an rng")
        self.policy, self.teacher, self.take_over = policy, teacher, take_over
        self.mix_p, self.rng = mix_p, rng
        self.needs_observation = bool(getattr(policy, "needs_observation", False))
        self.steps: list[dict] = []

    def on_visit(self, graph, node, observation) -> None:
        if hasattr(self.policy, "on_visit"):
            self.policy.on_visit(graph, node, observation)

    def step_info(self) -> dict:
        return self.policy.step_info() if hasattr(self.policy, "step_info") else {}

    def decide(self, graph, current, position, heading_rad, observation=None):
        answer = self.policy.decide(graph, current, position, heading_rad, observation)
        self.note(graph, position, answer[0])
        return self.executed(answer)

    def executed(self, answer: tuple) -> tuple:
        """The policy's answer to the decision just noted, or the teacher's choice in its place
        while the teacher takes over."""
        mixed = bool(self.mix_p) and self.rng.random() < self.mix_p  # drawn at every decision
        if len(self.steps) > self.take_over and not mixed:
            return answer
        teacher = self.steps[-1]["teacher"]
        return (None if teacher < 0 else teacher, *answer[1:])

    def note(self, graph, position, choice) -> None:
        """Record one decision (``choice``: a ghost id or None for STOP)."""
        ghosts = self.teacher.ghost_distances(graph)
        teacher = self.teacher.choose(graph, position)
        scores = {"policy_p": self.policy.token_probs()} if hasattr(self.policy, "token_probs") else {}
        self.steps.append({"here_m": _finite(self.teacher.distance_m(position)),
                           "ghost_m": {str(g): _finite(d) for g, d in ghosts.items()},
                           "choice": -1 if choice is None else int(choice),
                           "teacher": -1 if teacher is None else int(teacher), **scores})

    @staticmethod
    def shadowed(decide_batch):
        """A lock-step ``decide_batch`` over shadows, from one over the wrapped policies."""

        def decide(shadows, requests):
            answers = decide_batch([s.policy for s in shadows], requests)
            for s, r, a in zip(shadows, requests, answers):
                s.note(r.graph, r.position, a[0])
            return [s.executed(a) for s, a in zip(shadows, answers)]

        return decide


def _finite(d: float) -> float | None:
    return float(d) if math.isfinite(d) else None


def step_regret(step: dict) -> dict:
    """One shadow note -> agreement, regret_m (None unless both move to reachable ghosts) and
    closer (None when the policy stops)."""
    ghosts = {int(g): d for g, d in step["ghost_m"].items() if d is not None}
    choice, teacher = step["choice"], step["teacher"]
    regret = closer = None
    if choice >= 0 and choice in ghosts:
        if step["here_m"] is not None:
            closer = ghosts[choice] < step["here_m"]
        if teacher >= 0:
            regret = ghosts[choice] - min(ghosts.values())
    return {"agreement": choice == teacher, "regret_m": regret, "closer": closer}


def regret_by_step(records: list[dict], last_bucket: int = 9) -> list[dict]:
    """Per planning step t = 1 .. ``last_bucket`` (the last bucket pools t >= last_bucket): the
    number of steps, agreement (%), median and mean regret_m of the moves, the share of moves
    that end closer to the goal than here (%), the share of moves with regret >= 2 m (%), and
    agreement on route and off route (%, None where no step is; with their step counts)."""
    buckets: dict[int, list[dict]] = {}
    for rec in records:
        on_route = True
        for t, step in enumerate(shadow_notes(rec), start=1):
            r = step_regret(step)
            buckets.setdefault(min(t, last_bucket), []).append({**r, "on_route": on_route})
            on_route &= r["agreement"]
    rows = []
    for t in sorted(buckets):
        s = buckets[t]
        regrets = np.array([x["regret_m"] for x in s if x["regret_m"] is not None], float)
        closer = [x["closer"] for x in s if x["closer"] is not None]
        route = {k: [x["agreement"] for x in s if x["on_route"] == (k == "on")] for k in ("on", "off")}
        rows.append({"step": f"{t}+" if t == last_bucket else str(t), "steps": len(s),
                     "agreement": 100.0 * np.mean([x["agreement"] for x in s]),
                     **{f"{k}_route_agreement": 100.0 * float(np.mean(v)) if v else None for k, v in route.items()},
                     **{f"{k}_route_steps": len(v) for k, v in route.items()},
                     "median_regret_m": float(np.median(regrets)) if regrets.size else None,
                     "mean_regret_m": float(regrets.mean()) if regrets.size else None,
                     "closer": 100.0 * float(np.mean(closer)) if closer else None,
                     "big_regret": 100.0 * float(np.mean(regrets >= BIG_REGRET_M)) if regrets.size else None})
    return rows


TARGETS = ("new ghost", "earlier ghost", "STOP")


def target_kind(step: dict, previous: dict | None, choice: int) -> str:
    """What ``choice`` (a ghost id, -1 = STOP) at a shadow note is: a "new ghost" (not on the map
    at the previous decision ``previous``, so seen first from here), an "earlier ghost" (left on
    the map at an earlier decision: going back to an older frontier) or "STOP"."""
    if choice < 0:
        return "STOP"
    return "earlier ghost" if previous is not None and str(choice) in previous["ghost_m"] else "new ghost"


def agreement_by_target(records: list[dict]) -> list[dict]:
    """On route and off route (as in :func:`regret_by_step`), per kind of the teacher's target
    (:func:`target_kind`): how often the teacher picks it (% of the route's steps), how often the
    policy picks that kind (%), and the policy's agreement when the teacher picks it (%, None
    where it never does). Off route, going back to an earlier ghost is what recovery needs."""
    notes = {"on": [], "off": []}  # (teacher's kind, policy's kind, agreement)
    for rec in records:
        on_route, previous = True, None
        for step in shadow_notes(rec):
            agree = step["choice"] == step["teacher"]
            notes["on" if on_route else "off"].append(
                (target_kind(step, previous, step["teacher"]), target_kind(step, previous, step["choice"]), agree))
            on_route &= agree
            previous = step
    rows = []
    for route, n in notes.items():
        for kind in TARGETS:
            picked = [a for t, _, a in n if t == kind]
            rows.append({"route": route, "target": kind, "steps": len(picked),
                         "teacher_share": 100.0 * len(picked) / len(n) if n else None,
                         "policy_share": 100.0 * sum(c == kind for _, c, _ in n) / len(n) if n else None,
                         "agreement": 100.0 * float(np.mean(picked)) if picked else None})
    return rows


def first_big_regret(record: dict) -> int | None:
    """The first planning step (1-based) whose move has regret >= 2 m, or that stops where the
    teacher moves on; None if the route is never lost that way."""
    for t, step in enumerate(shadow_notes(record), start=1):
        r = step_regret(step)
        if (r["regret_m"] is not None and r["regret_m"] >= BIG_REGRET_M) or (step["choice"] < 0 <= step["teacher"]):
            return t
    return None


def shadow_notes(record: dict) -> list[dict]:
    """An evaluation record's teacher-shadow notes, one per decision (a clear error if it has none)."""
    if "shadow" not in record:
        raise DatasetError(f"episode {record.get('episode_id')}: no teacher shadow in its record "
                           f"(evaluate with EvalConfig.teacher_shadow=True)")
    return record["shadow"]
