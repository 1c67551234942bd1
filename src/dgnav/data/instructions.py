"""Instructions generated from a reference path and the scene's semantics.

R2R style (20-40 clause words, below): an initial turn, the doors taken (counted in corridors:
"take the second door on the left"), rooms entered and left, turns at decision points, one or two
landmarks passed (colour + category), and a stop landmark or stop room. RxR style (60-120 clause
words, longer paths): step by step, with distances, turn sizes and more landmarks.

The bands count the words of the clauses. Joining two clauses into one sentence ("x, then y." /
"x and y.") adds a word ("then" / "and") the bands leave out, so a text's words are its clause
words plus up to one per two clauses: an R2R-style text at the cap can run a few words past 40.
Above the band's top, clauses are dropped, the lowest priority first and of equals the latest on
the path: RxR's closing clause ("you have arrived"), landmarks, distances, turns, the initial
turn, a doorway into the next room of the same type. Doors, other room changes and the stop are
never dropped, so a path through many of them keeps more clause words than the top. Below the
band's bottom, landmarks not yet chosen are added, then fillers (the path's length, the start
room, "walk forward") while they last, so a path with few facts (an RxR-style text of a short
path) keeps fewer.

Every clause comes from a :class:`~dgnav.data.path_facts.PathFacts` entry, and the facts each
instruction states are returned with it so tests can check them against the scene. Several
phrasings per construct; the choice is deterministic given the random generator.
"""

from __future__ import annotations

from dataclasses import dataclass

from dgnav.data.path_facts import DoorCrossing, LandmarkPass, PathFacts, Turn

ORDINALS = {1: "first", 2: "second", 3: "third"}
ROOM_WORDS = {"hallway": "hallway", "hall": "open hall", "outside": "room"}

PHRASES = {
    "initial_turn": ["turn {d}", "turn to your {d}", "face {d}"],
    "initial_around": ["turn around", "turn back", "turn all the way around"],
    "door_count": ["take the {o} door on the {s}", "go through the {o} door on your {s}",
                   "enter the {o} doorway on the {s}"],
    "door_ahead": ["go through the door at the end of the hallway", "walk through the door ahead"],
    "exit": ["exit the {r}", "walk out of the {r}", "leave the {r}"],
    "enter": ["go into the {r}", "enter the {r}", "walk into the {r}"],
    "exit_to_hall": ["exit the {r} into the hallway", "walk out of the {r} to the hallway",
                     "leave the {r} and step into the hallway"],
    "turn": ["turn {d}", "make a {d}", "take a {d} turn", "go {d}"],
    "turn_hallway": ["turn {d} down the hallway", "turn {d} at the corner", "go {d} along the corridor"],
    "pass": ["walk past the {c} {k}", "go past the {c} {k}", "pass the {c} {k}"],
    "pass_side": ["pass the {c} {k} on your {s}", "walk by the {c} {k} on your {s}",
                  "keep the {c} {k} on your {s}"],
    "stop_object": ["stop next to the {c} {k}", "wait by the {c} {k}", "stop in front of the {c} {k}",
                    "stop when you reach the {c} {k}"],
    "stop_room": ["stop in the {r}", "wait inside the {r}", "stop once you are in the {r}"],
    "forward": ["walk forward", "go straight", "continue straight", "keep walking"],
    "distance": ["walk about {m} meters", "go forward roughly {m} meters", "continue for about {m} meters"],
    "see": ["you will see a {c} {k} on your {s}", "there is a {c} {k} to your {s}",
            "notice the {c} {k} on the {s}"],
    "start_room": ["you start in the {r}", "you are in the {r}", "begin in the {r}"],
    "arrive": ["that is your goal", "you have arrived", "this is where you stop"],
}


@dataclass(frozen=True)
class SubInstruction:
    """One clause of an instruction: its characters ``text[start:end]`` and where along the
    reference path (metres from the start) the event it describes happens."""

    start: int
    end: int
    at_m: float


@dataclass(frozen=True)
class GeneratedInstruction:
    text: str
    style: str
    facts: tuple[tuple, ...]  # ("door", door_id, ordinal, side), ("turn", vertex, direction), ...
    sub_instructions: tuple[SubInstruction, ...] = ()  # one per fact, in text order

    @property
    def num_words(self) -> int:
        return len(self.text.split())


@dataclass(frozen=True)
class _Clause:
    at_m: float
    priority: int  # lower is dropped first when too long
    text: str
    fact: tuple


def _room(room_type: str) -> str:
    return ROOM_WORDS.get(room_type, room_type)


class _Writer:
    def __init__(self, rng):
        self.rng = rng

    def say(self, key: str, **kw) -> str:
        options = PHRASES[key]
        return options[int(self.rng.integers(len(options)))].format(**kw)


def _room_at(facts: PathFacts, at_m: float) -> str:
    for visit in facts.visits:
        if visit.start_m <= at_m <= visit.end_m + 1e-9:
            return visit.room_type
    return facts.visits[-1].room_type if facts.visits else "room"


def _door_clause(w: _Writer, c: DoorCrossing) -> _Clause:
    if c.side in ("left", "right") and c.ordinal in ORDINALS:
        text = w.say("door_count", o=ORDINALS[c.ordinal], s=c.side)
        if c.to_type not in ("hallway", "outside") and w.rng.random() < 0.5:
            text += f" into the {_room(c.to_type)}"
        return _Clause(c.at_m, 9, text, ("door", c.door_id, c.ordinal, c.side))
    if c.side == "ahead" and c.to_type != "hallway":
        return _Clause(c.at_m, 8, w.say("door_ahead") + f" into the {_room(c.to_type)}",
                       ("door", c.door_id, None, "ahead"))
    if c.to_type == "hallway":
        return _Clause(c.at_m, 8, w.say("exit_to_hall", r=_room(c.from_type)), ("exit", c.from_type))
    if c.from_type == c.to_type:
        return _Clause(c.at_m, 7, f"go through the doorway into the next {_room(c.to_type)}",
                       ("enter", c.to_type))
    if c.from_type != "hallway" and w.rng.random() < 0.4:
        text = w.say("exit", r=_room(c.from_type)) + " and " + w.say("enter", r=_room(c.to_type))
        return _Clause(c.at_m, 8, text, ("enter", c.to_type))
    return _Clause(c.at_m, 8, w.say("enter", r=_room(c.to_type)), ("enter", c.to_type))


def _turn_clause(w: _Writer, t: Turn, facts: PathFacts, fine: bool) -> _Clause:
    d = t.direction
    if d == "around":
        text = w.say("initial_around")
    elif _room_at(facts, t.at_m) == "hallway":
        text = w.say("turn_hallway", d=d)
    else:
        text = w.say("turn", d=d)
    if fine and d != "around":
        size = abs(t.angle_deg)
        text = text.replace("turn ", "turn slightly " if size < 60 else ("turn sharply " if size > 120 else "turn "), 1)
    return _Clause(t.at_m, 5, text, ("turn", t.vertex, d))


def _landmark_clause(w: _Writer, lm: LandmarkPass, see: bool = False) -> _Clause:
    if see and lm.side:
        text = w.say("see", c=lm.color, k=lm.category, s=lm.side)
    elif w.rng.random() < 0.5 and lm.side:
        text = w.say("pass_side", c=lm.color, k=lm.category, s=lm.side)
    else:
        text = w.say("pass", c=lm.color, k=lm.category)
    return _Clause(lm.at_m, 3, text, ("landmark", lm.object_id, lm.side))


def _stop_clause(w: _Writer, facts: PathFacts) -> _Clause:
    if facts.stop_object is not None:
        s = facts.stop_object
        return _Clause(facts.length_m, 10, w.say("stop_object", c=s.color, k=s.category),
                       ("stop_object", s.object_id))
    return _Clause(facts.length_m, 10, w.say("stop_room", r=_room(facts.goal_room_type)),
                   ("stop_room", facts.goal_room_type))


def _join(w: _Writer, clauses: list[_Clause]) -> tuple[str, tuple[SubInstruction, ...]]:
    """Clauses into sentences of one or two clauses ("x, then y." / "x and y."), with each
    clause's character span in the text."""
    text, subs, k = "", [], 0
    while k < len(clauses):
        pair = k + 1 < len(clauses) and w.rng.random() < 0.6
        glue = (", then " if w.rng.random() < 0.6 or " and " in clauses[k].text else " and ") if pair else ""
        start = len(text) + (1 if text else 0)  # sentences are joined by one space
        sentence = clauses[k].text + glue + (clauses[k + 1].text if pair else "")
        text += (" " if text else "") + sentence[0].upper() + sentence[1:] + "."
        subs.append(SubInstruction(start, start + len(clauses[k].text), clauses[k].at_m))
        if pair:
            second = start + len(clauses[k].text) + len(glue)
            subs.append(SubInstruction(second, second + len(clauses[k + 1].text), clauses[k + 1].at_m))
        k += 2 if pair else 1
    return text, tuple(subs)


def generate_instruction(facts: PathFacts, rng, style: str = "r2r") -> GeneratedInstruction:
    """An instruction for the path described by ``facts`` ("r2r" or "rxr" style)."""
    if style not in ("r2r", "rxr"):
        raise ValueError(f"style must be 'r2r' or 'rxr', got {style!r}")
    w, fine = _Writer(rng), style == "rxr"
    clauses: list[_Clause] = []
    if abs(facts.initial_turn_deg) >= 150:
        clauses.append(_Clause(0.0, 6, w.say("initial_around"), ("initial", "around")))
    elif abs(facts.initial_turn_deg) >= 35:
        d = "left" if facts.initial_turn_deg > 0 else "right"
        clauses.append(_Clause(0.0, 6, w.say("initial_turn", d=d), ("initial", d)))
    for c in facts.crossings:
        clauses.append(_door_clause(w, c))
    crossing_at = [c.at_m for c in facts.crossings]
    for t in facts.turns:  # turns right at a door are implied by taking the door
        if all(abs(t.at_m - a) > 1.0 for a in crossing_at) and t.at_m < facts.length_m - 0.5:
            clauses.append(_turn_clause(w, t, facts, fine))
    stop_id = facts.stop_object.object_id if facts.stop_object else None
    landmarks = [lm for lm in facts.landmarks if lm.object_id != stop_id]
    order = [int(k) for k in rng.permutation(len(landmarks))]
    n_landmarks = 5 if fine else int(rng.integers(1, 3))
    chosen = sorted(order[:n_landmarks])
    clauses += [_landmark_clause(w, landmarks[k], see=fine and w.rng.random() < 0.4) for k in chosen]
    clauses.sort(key=lambda c: c.at_m)
    if fine:  # distances between events, step by step
        timed, last = [], 0.0
        for c in clauses:
            if c.at_m - last >= 2.0:
                timed.append(_Clause(c.at_m - 1e-3, 4, w.say("distance", m=int(round(c.at_m - last))), ("move",)))
            timed.append(c)
            last = max(last, c.at_m)
        clauses = timed
    clauses.append(_stop_clause(w, facts))
    if fine:
        clauses.append(_Clause(facts.length_m + 1e-3, 1, w.say("arrive"), ("arrive",)))
    lo, hi = (60, 120) if fine else (20, 40)  # clause words (module doc): the joining words are not counted
    while _count(clauses) > hi and any(c.priority < 8 for c in clauses):
        drop = min((c for c in clauses if c.priority < 8), key=lambda c: (c.priority, -c.at_m))
        clauses.remove(drop)
    spare = [lm for k, lm in enumerate(landmarks) if k not in chosen]
    while _count(clauses) < lo and spare:
        clauses.append(_landmark_clause(w, spare.pop(0), see=fine))
        clauses.sort(key=lambda c: c.at_m)
    fillers = [_Clause(facts.length_m - 1e-3, 2, w.say("distance", m=max(1, int(round(facts.length_m)))), ("move",)),
               _Clause(-1.0, 2, w.say("start_room", r=_room(facts.visits[0].room_type if facts.visits else "room")),
                       ("start_room",)),
               _Clause(-0.5, 2, w.say("forward"), ("move",))]
    while _count(clauses) < lo and fillers:
        clauses.append(fillers.pop(0))
        clauses.sort(key=lambda c: c.at_m)
    text, subs = _join(w, clauses)
    return GeneratedInstruction(text, style, tuple(c.fact for c in clauses), subs)


def _count(clauses) -> int:
    return sum(len(c.text.split()) for c in clauses)
