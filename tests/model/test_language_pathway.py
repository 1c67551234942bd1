"""The planner's language pathway works end to end: with frozen MiniLM features it learns, from
a few hundred updates, to pick the ghost on the side an instruction names, and it generalises
to instructions it never saw. (The quick profile's trained planner does not use language;
this test rules out a broken pathway as the cause.)"""

import numpy as np
import torch
import torch.nn.functional as F

from dgnav.model.batch import StepRecord, collate
from dgnav.model.encoders import InstructionEncoder, InstructionEncoderConfig
from dgnav.model.policy import DGNavPlanner, PlannerConfig

VERBS = ("Turn", "Go", "Face", "Bear", "Head")
ENDINGS = (" and walk to the kitchen.", " past the sofa.", ", then stop by the bed.", " into the hallway.",
           " at the door.")


def side_step(rng, side: int) -> StepRecord:
    """One visited node and two ghosts 2 m away, one on each side in random order; the label is
    the ghost on ``side`` (+1 left, -1 right)."""
    bearings = rng.permutation([rng.uniform(0.3, 2.8), -rng.uniform(0.3, 2.8)])
    pos = np.zeros((4, 7), np.float32)
    pos[2:, 0], pos[2:, 1] = np.sin(bearings), np.cos(bearings)
    pos[1:, 3], pos[2:, 4], pos[2:, 5] = 1.0, 2 / 30, 2 / 30
    dist = np.array([[0, 0, 0, 0], [0, 0, 2, 2], [0, 2, 0, 4], [0, 2, 4, 0]], np.float32)
    return StepRecord(1, [0, 1], [[0], [6]], pos, dist, label=2 + int(np.argmax(np.sin(bearings) * side > 0)))


def test_planner_learns_left_and_right_from_words_and_generalises():
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    texts = [f"{v} {d}{e}" for v in VERBS for d in ("left", "right") for e in ENDINGS]
    sides = [1 if " left" in t else -1 for t in texts]
    encoder = InstructionEncoder(InstructionEncoderConfig(layer=PlannerConfig().text_layer))  # the planner's features
    words = [e.words for e in encoder.encode(texts)]
    held_out = set(range(0, len(texts), 5))  # one ending per verb and side is never trained on
    train = [i for i in range(len(texts)) if i not in held_out]
    views = np.zeros((1, 12, 32), np.float32)
    model = DGNavPlanner(PlannerConfig(hidden=64, heads=2, graph_layers=2, text_layers=1, pano_layers=0,
                                       view_dim=32, dropout=0.0, esem_hidden=16))
    opt = torch.optim.AdamW(model.param_groups(1e-3, 1e-2))

    def batch(ids):
        return collate([side_step(rng, sides[i]) for i in ids], [views] * len(ids), [words[i] for i in ids])

    for _ in range(250):
        x, y = batch(rng.choice(train, 16))
        loss = F.cross_entropy(model(x)["logits"], y)
        opt.zero_grad()
        loss.backward()
        opt.step()
    model.eval()
    with torch.no_grad():
        x, y = batch(sorted(held_out) * 8)
        accuracy = float((model(x)["logits"].argmax(-1) == y).float().mean())
    assert accuracy >= 0.95  # chance is 0.5 (STOP is never the label)
