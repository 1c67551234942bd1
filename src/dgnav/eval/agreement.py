"""Teacher agreement of a planner on recorded teacher rollouts (Stage A), off-policy.

For every labelled step of some rollouts, the planner's argmax token is compared with the
teacher's label, broken down by step index and, at the first step, by the turn the
instruction's first clause asks for (:func:`first_turn`). Run once with the true words and
once with the words shuffled across rollouts (:func:`with_shuffled_words`): where the two
agree equally, the planner decides without reading the instruction.

The first-step figures are the sharpest language check: at step 0 the map holds only the
start node and its ghosts, so the teacher's ghost is picked out by the first turn alone.
:func:`turn_rule_agreement` is their yardstick: a two-feature rule (the first turn's sector,
then the farthest ghost in it) with no learning at all. The second decision is where a planner
that reads the first turn can misread it: :func:`turn_repeat_rate` counts how often it turns
that way again, against the teacher.
"""

from __future__ import annotations

import copy
import re

import numpy as np
import torch

from dgnav.eval.shuffle import shuffled_across_paths
from dgnav.model.policy import DGNavPlanner
from dgnav.train.step_samples import StepSamples

TURNS = ("left", "right", "around", "none")
TURN_BEARING_RAD = {"left": np.pi / 2, "right": -np.pi / 2, "around": np.pi, "none": 0.0}  # + = to the left


def first_turn(text: str) -> str:
    """The turn of an instruction's first clause (up to the first comma, full stop, "and" or
    "then"): "left", "right", "around" ("around" / "back") or "none". A reading of our
    generator's English (:mod:`dgnav.data.instructions`), not a parser."""
    first = re.split(r"[,.;]| and | then ", text.lower(), maxsplit=1)[0]
    for word in ("left", "right", "around", "back"):
        if re.search(rf"\b{word}\b", first):
            return "around" if word == "back" else word
    return "none"


def with_shuffled_words(samples: StepSamples, seed: int = 0) -> StepSamples:
    """A shallow copy of ``samples`` whose rollouts read each other's words: a fixed permutation
    that gives no rollout the words of its own path (its ``trajectory_id``, else its
    ``episode_id``; :func:`~dgnav.eval.shuffle.shuffled_across_paths`, as SR's shuffled control)."""
    out = copy.copy(samples)
    paths = [r.get("trajectory_id", r.get("episode_id", i)) for i, r in enumerate(samples.rollouts)]
    perm = shuffled_across_paths(paths, np.random.default_rng(seed))
    out.words = [samples.words[p] for p in perm]
    return out


@torch.no_grad()
def teacher_agreement(planner: DGNavPlanner, samples: StepSamples, last_bucket: int = 5,
                      rollouts_per_batch: int = 16) -> dict[str, dict]:
    """Agreement (%) and step counts: "all", "move" / "stop" (by the label), "move_new" /
    "move_earlier" (the labelled ghost first seen from this step's node, or from an earlier
    one: going back, :func:`label_target`), "step0" .. "step{last_bucket}"
    (the last pools the later steps), and "step0_<turn>" / "step1_<turn>" for each :data:`TURNS`
    (the first turn of the rollout's own instruction, also when its words are shuffled) at the
    first two steps."""
    was = planner.training
    planner.eval()
    hits: dict[str, list[int]] = {}
    ids = range(len(samples.rollouts))
    for i in range(0, len(ids), rollouts_per_batch):
        chunk = list(ids[i:i + rollouts_per_batch])
        x, y = samples.rollout_batch(chunk)
        ok = (planner(x)["logits"].argmax(-1) == y).tolist()
        steps = [samples.index[k] for r in chunk for k in samples.steps_of[r]]
        for (r, j), good, label in zip(steps, ok, y.tolist()):
            keys = ["all", "stop" if label == 0 else "move", f"step{min(j, last_bucket)}"]
            if label:
                keys.append(f"move_{label_target(samples.rollouts[r]['records'][j])}")
            if j < 2:
                keys.append(f"step{j}_{first_turn(samples.rollouts[r]['instructions'][0])}")
            _tally(hits, keys, good)
    planner.train(was)
    return _rates(hits)


def label_target(record) -> str:
    """"earlier" if the ghost labelled at ``record`` (a move) was first seen from an earlier node,
    so the teacher goes back (:attr:`~dgnav.model.batch.StepRecord.goes_back`), else "new" (the
    off-policy twin of :func:`dgnav.eval.regret.target_kind`). Read from the record alone, so a
    relabelled one-step rollout is told apart too."""
    return "earlier" if record.goes_back else "new"


def turn_rule_agreement(samples: StepSamples, sector_deg: float = 60.0) -> dict[str, dict]:
    """Teacher agreement at the first step of a rule that reads only the first turn: among the
    ghosts whose bearing lies within ``sector_deg`` of the turn's (:data:`TURN_BEARING_RAD`),
    the farthest; with none there, the ghost whose bearing is nearest the turn's. Keys and step
    counts as :func:`teacher_agreement`'s "step0" and "step0_<turn>". The rule stops only where the
    map has no ghost, so elsewhere a first step labelled STOP counts against it."""
    hits: dict[str, list[int]] = {}
    for rollout in samples.rollouts:
        record = rollout["records"][0]
        if record.label < 0:
            continue
        turn = first_turn(rollout["instructions"][0])
        ghosts = record.pos_features[1 + record.num_visited:]  # (G, 7): sin, cos of the bearing, ..., distance
        off = _off_turn_rad(ghosts, turn)
        inside = off <= np.radians(sector_deg)
        if not len(ghosts):
            token = 0  # STOP, the only choice
        else:
            pick = int(np.where(inside, ghosts[:, 4], -1.0).argmax()) if inside.any() else int(off.argmin())
            token = 1 + record.num_visited + pick
        _tally(hits, ("step0", f"step0_{turn}"), token == record.label)
    return _rates(hits)


@torch.no_grad()
def turn_repeat_rate(planner: DGNavPlanner, samples: StepSamples, sector_deg: float = 60.0) -> dict:
    """At the second decision (step 1) of rollouts whose first clause names a turn: how often the
    planner's choice, and the teacher's, is a ghost within ``sector_deg`` of that turn's bearing,
    now taken from the agent's new heading -- the first turn made a second time. Returns
    {"planner": %, "teacher": %, "steps": n}; a planner far above the teacher re-applies a clause
    it has already followed."""
    was = planner.training
    planner.eval()
    ks = [k for k, (r, j) in enumerate(samples.index)
          if j == 1 and first_turn(samples.rollouts[r]["instructions"][0]) != "none"]
    counts = {"planner": 0, "teacher": 0}
    for i in range(0, len(ks), 128):
        chunk = ks[i:i + 128]
        x, y = samples.batch(chunk)
        first_ghost = 1 + x.visited_index.shape[1]  # in the batch's padded layout [STOP, visited, ghosts]
        picks = planner(x)["logits"].argmax(-1).tolist()
        for k, pick, label in zip(chunk, picks, y.tolist()):
            r, j = samples.index[k]
            record = samples.rollouts[r]["records"][j]
            ghosts = record.pos_features[1 + record.num_visited:]  # (G, 7); STOP and visited nodes are no turn
            inside = _off_turn_rad(ghosts, first_turn(samples.rollouts[r]["instructions"][0])) <= np.radians(sector_deg)
            counts["planner"] += int(pick >= first_ghost and inside[pick - first_ghost])
            counts["teacher"] += int(label >= first_ghost and inside[label - first_ghost])
    planner.train(was)
    n = len(ks)
    return {k: 100.0 * v / max(n, 1) for k, v in counts.items()} | {"steps": n}


def _off_turn_rad(pos_features: np.ndarray, turn: str) -> np.ndarray:
    """(T,) angle (rad, in [0, pi]) between each token's bearing (position features 0, 1: sin, cos)
    and the bearing of ``turn``."""
    bearing = np.arctan2(pos_features[:, 0], pos_features[:, 1])
    return np.abs(np.angle(np.exp(1j * (bearing - TURN_BEARING_RAD[turn]))))


def _tally(hits: dict[str, list[int]], keys, good: bool) -> None:
    for key in keys:
        h = hits.setdefault(key, [0, 0])
        h[0], h[1] = h[0] + int(good), h[1] + 1


def _rates(hits: dict[str, list[int]]) -> dict[str, dict]:
    return {k: {"agreement": 100.0 * a / n, "steps": n} for k, (a, n) in sorted(hits.items())}
