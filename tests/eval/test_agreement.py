from types import SimpleNamespace

import numpy as np
import pytest
import torch

from dgnav.eval.agreement import (
    first_turn,
    label_target,
    teacher_agreement,
    turn_repeat_rate,
    turn_rule_agreement,
    with_shuffled_words,
)
from dgnav.model.batch import StepRecord
from dgnav.model.policy import DGNavPlanner
from dgnav.train.step_metrics import evaluate_steps
from dgnav.train.step_samples import StepSamples
from tests.train.test_stage_a_training import PLANNER, rollouts, words  # noqa: F401 (a fixture)


def test_first_turn_reads_the_first_clause_only():
    assert first_turn("Turn left and walk to the kitchen, then turn right.") == "left"
    assert first_turn("Walk ahead, turn right at the sofa.") == "none"
    assert first_turn("turn around. go right") == "around"
    assert first_turn("Go back through the door and stop") == "around"
    assert first_turn("Exit the bedroom on your right") == "right"
    assert first_turn("Brightly lit room ahead; stop.") == "none"  # whole words only


class AlwaysStop(torch.nn.Module):
    def forward(self, x):
        logits = torch.full(x.node_type.shape, -1.0)
        logits[:, 0] = 1.0
        return {"logits": logits}


def test_teacher_agreement_counts_steps_by_kind(rollouts):  # noqa: F811
    data, _ = rollouts
    samples = StepSamples(data, words())
    res = teacher_agreement(AlwaysStop(), samples, last_bucket=2)
    labels = [data[i]["records"][j].label for i, j in samples.index]
    assert res["all"]["steps"] == len(labels)
    assert res["stop"] == {"agreement": 100.0, "steps": labels.count(0)}
    assert res["move"]["agreement"] == 0.0
    assert res["step0_right"]["steps"] == res["step0_left"]["steps"] == 2  # two goals on each side
    assert sum(res[f"step{k}"]["steps"] for k in range(3)) == len(labels)
    assert res["move_new"]["steps"] + res.get("move_earlier", {"steps": 0})["steps"] == res["move"]["steps"]

    torch.manual_seed(0)
    model = DGNavPlanner(PLANNER)
    plain = teacher_agreement(model, samples)
    assert plain["all"]["agreement"] == pytest.approx(100 * evaluate_steps(model, samples)["accuracy"])
    shuffled = with_shuffled_words(samples, seed=1)
    assert sorted(map(id, shuffled.words)) == sorted(map(id, samples.words))  # a permutation
    assert samples.words == [o[0] for o in samples.options]  # the original is left as it was
    assert shuffled.rollouts is samples.rollouts and teacher_agreement(model, shuffled)["all"]["steps"] == len(labels)


def test_shuffled_words_never_come_from_the_rollouts_own_path():
    # six rollouts on three paths, two instructions each: a plain permutation of six gives some
    # rollout its own path's words with probability about 0.9
    texts = [f"path {t} words {k}" for t in range(3) for k in range(2)]
    data = [{"records": [StepRecord(1, [0], [[0]], np.zeros((3, 7), np.float32), np.zeros((3, 3), np.float32), 2)],
             "episode_id": f"e{i}", "trajectory_id": str(i // 2), "instructions": [t]} for i, t in enumerate(texts)]
    samples = StepSamples(data, {t: np.full((2, 4), i, np.float32) for i, t in enumerate(texts)})
    for seed in range(20):
        shuffled = with_shuffled_words(samples, seed)
        got = [int(w[0, 0]) // 2 for w in shuffled.words]  # the path whose words each rollout reads
        assert all(g != i // 2 for i, g in enumerate(got)), (seed, got)
        assert sorted(int(w[0, 0]) for w in shuffled.words) == list(range(6))
    same = with_shuffled_words(samples, 3)
    assert all(a is b for a, b in zip(same.words, with_shuffled_words(samples, 3).words))  # fixed by the seed


def _first_step(bearings_deg, dist_m, label_ghost, text):
    """A rollout whose only record is a first step: the start node and ghosts at these bearings
    (deg, + = left) and distances, the teacher's label on ghost ``label_ghost``."""
    g = len(bearings_deg)
    pos = np.zeros((2 + g, 7), np.float32)
    b = np.radians(bearings_deg)
    pos[2:, 0], pos[2:, 1], pos[2:, 4] = np.sin(b), np.cos(b), np.asarray(dist_m) / 30
    record = StepRecord(1, list(range(g)), [[0]] * g, pos, np.zeros((2 + g, 2 + g), np.float32), 2 + label_ghost)
    return {"records": [record], "instructions": [text]}


def test_turn_rule_picks_the_farthest_ghost_in_the_turns_sector():
    cases = [
        _first_step([80, 100, -90, 0], [1.0, 2.5, 3.0, 3.0], 1, "Turn left and go."),  # farthest on the left: hit
        _first_step([80, 100, -90, 0], [1.0, 2.5, 3.0, 3.0], 0, "Turn left and go."),  # the nearer one: miss
        _first_step([10, 170], [1.0, 1.0], 1, "Turn around, then stop."),  # within 60 deg of 180: hit
        _first_step([100, -110], [1.0, 2.0], 0, "Walk ahead."),  # none within 60 deg: the nearest bearing
        _first_step([20, -40], [2.0, 1.0], 1, "Turn right. Walk on."),  # -40 is in the right sector
    ]
    stop = _first_step([0], [1.0], 0, "Stop here.")
    stop["records"][0].label = 0  # the rule moves while it can: a first step labelled STOP is a miss
    stuck = _first_step([], [], 0, "Turn left.")
    stuck["records"][0].label = 0  # no ghost at all: the rule stops, as the teacher does
    res = turn_rule_agreement(SimpleNamespace(rollouts=[*cases, stop, stuck]))
    assert res["step0"] == {"agreement": pytest.approx(500 / 7), "steps": 7}
    assert res["step0_left"] == {"agreement": pytest.approx(200 / 3), "steps": 3}
    assert res["step0_around"]["agreement"] == 100.0 and res["step0_right"]["agreement"] == 100.0
    assert res["step0_none"] == {"agreement": 50.0, "steps": 2}


class LeftmostGhost(torch.nn.Module):
    """Picks the ghost with the largest sin(bearing): the one furthest to the left."""

    def forward(self, x):
        logits = x.pos_features[..., 0].clone()
        return {"logits": logits.masked_fill(x.node_type != 2, float("-inf"))}


def _two_steps(second_bearings_deg, label_ghost, text, visited=2):
    """A rollout of two records: a first step, then a second decision (``visited`` nodes) with
    ghosts at these bearings (deg, + = left of the new heading), the teacher's label on
    ``label_ghost`` (None: STOP)."""
    first = _first_step([0.0], [2.0], 0, text)["records"][0]
    g, n = len(second_bearings_deg), 1 + visited + len(second_bearings_deg)
    pos = np.zeros((n, 7), np.float32)
    b = np.radians(second_bearings_deg)
    pos[1 + visited:, 0], pos[1 + visited:, 1] = np.sin(b), np.cos(b)
    pos[1:1 + visited, 0], pos[1:1 + visited, 1] = 1.0, 0.0  # visited nodes to the left: never a pick
    label = 0 if label_ghost is None else 1 + visited + label_ghost
    second = StepRecord(visited, list(range(g)), [[12]] * g, pos, np.zeros((n, n), np.float32), label)
    return {"episode_id": text, "instructions": [text], "records": [first, second],
            "views": np.zeros((visited, 12, 8), np.float32)}


def test_turn_repeat_rate_counts_second_decisions_in_the_first_turns_sector():
    data = [
        _two_steps([90, 0], 1, "Turn left and go."),  # planner left again (90), teacher ahead (0)
        _two_steps([90, 0], 0, "Turn left, then stop."),  # both left again
        _two_steps([30, -80], 1, "Turn right."),  # planner 30 (not in the right sector), teacher -80 (right again)
        _two_steps([-100, 20], 0, "Go right and wait."),  # planner 20; teacher -100 (right again)
        _two_steps([30, -80], None, "Turn around."),  # 30 is not around; the teacher stops
        _two_steps([90, 0], 1, "Walk ahead."),  # no first turn: not counted
        _two_steps([95, -10], 0, "Turn left here.", visited=3),  # both left again; the batch pads 2 nodes to 3
    ]
    text_words = {d["instructions"][0]: np.ones((2, 384), np.float32) for d in data}
    res = turn_repeat_rate(LeftmostGhost(), StepSamples(data, text_words))
    assert res == {"planner": 50.0, "teacher": pytest.approx(400 / 6), "steps": 6}
    res = teacher_agreement(LeftmostGhost(), StepSamples(data, text_words))
    assert res["step1_left"] == {"agreement": pytest.approx(200 / 3), "steps": 3}  # second decisions, by first turn
    assert res["step1_none"]["steps"] == 1


def test_label_target_tells_a_new_ghost_from_one_left_at_an_earlier_step():
    def record(visited, first_seen, label_ghost):  # first_seen: ghost id -> the node that first saw it
        ghosts = list(first_seen)
        n = 1 + visited + len(ghosts)
        sources = [[first_seen[g] * 12 + 5, (visited - 1) * 12] for g in ghosts]  # all re-seen from here
        return StepRecord(visited, ghosts, sources, np.zeros((n, 7), np.float32),
                          np.zeros((n, n), np.float32), 1 + visited + ghosts.index(label_ghost))
    steps = [record(1, {0: 0, 1: 0}, 1), record(2, {0: 0, 2: 1, 3: 1}, 3), record(3, {0: 0, 2: 1, 4: 2}, 0)]
    assert [label_target(s) for s in steps] == ["new", "new", "earlier"]  # ghost 0: seen first at step 0


def test_the_first_clause_ends_at_and_or_then():
    """A turn after " and " or " then " belongs to a later clause: the first asks for none."""
    assert first_turn("Walk ahead and turn right at the sofa.") == "none"
    assert first_turn("Go straight then turn left.") == "none"
    assert first_turn("Leave the landing and go back") == "none"
    assert first_turn("Turn left then go right") == "left"


def test_teacher_agreement_leaves_the_planner_in_the_mode_it_found():
    """It scores in eval mode and hands the planner back as it was (a training run's planner keeps training)."""
    data = [_two_steps([90, 0], 1, "Turn left and go.")]
    samples = StepSamples(data, {"Turn left and go.": np.ones((2, 384), np.float32)})
    seen = []

    class Probe(LeftmostGhost):
        def forward(self, x):
            seen.append(self.training)
            return super().forward(x)

    for mode in (True, False):
        planner = Probe().train(mode)
        teacher_agreement(planner, samples)
        turn_repeat_rate(planner, samples)
        assert planner.training is mode
    assert seen == [False] * 4
