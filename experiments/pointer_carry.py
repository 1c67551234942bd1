"""A sub-instruction pointer that is told where it was: an offline check of the progress lead.

    python experiments/pointer_carry.py SEED EPOCHS [VARIANT...]

``experiments/pointer_probe.py`` finds the reading recipe's pointer right about the clause to
follow at 90 % of first-clause steps but 54-71 % later on: each Stage A step is seen alone, so the
pointer must infer from the map how much of the route is done. Here two planners of the notebooks'
size with the pointer (weight 0.25, as ``configs/dgnav_reading.yaml``) train for EPOCHS passes over
the plain Stage A train rollouts, each reading one of 20 generated instructions per epoch (their
sub-instructions known), with the same seed and draws:

* ``plain``: the pointer as in the core;
* ``carry``: the pointer's query also gets the mean word feature of the sub-instruction of the
  previous step (through a linear map that starts at zero; none at a rollout's first step): in
  training the true one, on a rollout the one it pointed at itself the step before;
* ``plain_w1``: ``plain`` with the pointer loss weighted 1 instead of 0.25;
* ``carry_own``: as ``carry``, but in training each step is fed, with probability 1/2, the clause
  the pointer itself pointed at the step before (from a first, teacher-fed pass over the batch)
  instead of the true one: one step of scheduled sampling, so that it learns to advance on its own.

Default variants: plain, carry.

Printed for each, on the val_seen rollouts reading one generated instruction each (as
``pointer_probe.py``): the share of steps whose pointed clause (most pointer mass) is the one to
follow, on the first, middle and last clauses; ``carry`` both fed the true previous clause and fed
its own; and teacher agreement. Run from the folder holding runs/ (profile: $DGNAV_PROFILE).
"""
import sys
import time

import numpy as np
import torch
import torch.nn.functional as F
from feature_probe import PROFILE, SMALL, batches, optimizer  # experiments/ is on the path
from pointer_probe import clause_mass, generated_val

from dgnav.data.sub_instructions import current_sub_instruction
from dgnav.model.planner_inputs import NODE_GHOST, NODE_PAD, NODE_STOP, masked_mean
from dgnav.model.policy import DGNavPlanner, PlannerConfig
from dgnav.model.sub_instruction import pointer_loss
from dgnav.run_paths import RunPaths
from dgnav.train.stage_a_data import stage_a_samples


def span_mean(words: torch.Tensor, spans: torch.Tensor) -> torch.Tensor:
    """Mean of words (B, L, D) over each step's span (B, 2) [start, end); zeros where start < 0."""
    index = torch.arange(words.shape[1])[None]  # (1, L)
    inside = (index >= spans[:, :1]) & (index < spans[:, 1:]) & (spans[:, :1] >= 0)  # (B, L)
    return masked_mean(words, inside)


def forward(model, carry, x, prev_spans):
    """The planner's forward with the pointer's query shifted by ``carry`` (mean word of the previous
    clause), or as the core's when ``carry`` is None: (logits (B, N), pointer logits (B, L))."""
    words, word_valid, pooled, v0 = model.input_tokens(x)
    v, _ = model.graph(v0, x.node_type != NODE_PAD, x.dist_m, words, word_valid, pooled, False)
    logits = model.head(v).squeeze(-1)
    state = v[:, 0] if carry is None else v[:, 0] + carry(span_mean(words, prev_spans))
    pointer_logits, match = model.pointer(state, words, word_valid, v0)
    choosable = (x.node_type == NODE_STOP) | (x.node_type == NODE_GHOST)
    return (logits + match).masked_fill(~choosable, float("-inf")), pointer_logits


def previous(spans: torch.Tensor, steps, samples) -> torch.Tensor:
    """Each step's previous step's span (B, 2) in its rollout (-1, -1 at a rollout's first step)."""
    out = torch.full_like(spans, -1)
    for row in range(1, len(steps)):
        if samples.index[steps[row]][0] == samples.index[steps[row - 1]][0]:
            out[row] = spans[row - 1]
    return out


def own_previous(pointer_logits: torch.Tensor, steps, samples) -> torch.Tensor:
    """Each step's previous step's clause as the pointer pointed at it (most mass), as word-piece
    spans (B, 2); (-1, -1) at a rollout's first step or where the drawn text's clauses are unknown."""
    p = torch.softmax(pointer_logits.detach(), -1).numpy()
    pointed = torch.full((len(steps), 2), -1, dtype=torch.long)
    for row, k in enumerate(steps):
        i = samples.index[k][0]
        spans = samples.sub_instructions.get(samples.texts[i][samples.drawn[i]])
        if spans is not None:
            pointed[row] = torch.as_tensor(spans[int(clause_mass(p[row], spans).argmax()), :2].astype(np.int64))
    return previous(pointed, steps, samples)


def train(seed: int, epochs: int, variant: str, samples):
    torch.manual_seed(seed)
    model = DGNavPlanner(PlannerConfig.preset("dgnav", **SMALL, sub_instruction_pointer=True))
    carry = None
    if variant in ("carry", "carry_own"):
        carry = torch.nn.Linear(model.config.hidden, model.config.hidden, bias=False)
        torch.nn.init.zeros_(carry.weight)
    opt = optimizer(model)
    if carry is not None:
        opt.add_param_group({"params": carry.parameters(), "lr": 3e-4})
    rng, weight = np.random.default_rng(seed), 1.0 if variant.endswith("_w1") else 0.25
    torch.manual_seed(seed + 1000)
    for steps in batches(samples, seed, epochs, rng):
        x, labels = samples.batch(steps)
        spans = samples.pointer_targets(steps)
        prev = previous(spans, steps, samples)
        if variant == "carry_own":  # half the steps fed the pointer's own previous clause (a teacher-fed pass)
            with torch.no_grad():
                own = own_previous(forward(model, carry, x, prev)[1], steps, samples)
            prev = torch.where(torch.rand(len(steps), 1) < 0.5, own, prev)
        logits, pointer_logits = forward(model, carry, x, prev)
        loss = F.cross_entropy(logits, labels) + weight * pointer_loss(pointer_logits, spans)
        opt.zero_grad()
        loss.backward()
        params = list(model.parameters()) + ([] if carry is None else list(carry.parameters()))
        torch.nn.utils.clip_grad_norm_(params, 1.0)
        opt.step()
    model.eval()
    return model, carry


@torch.inference_mode()
def score(model, carry, samples, subs, feed: str) -> str:
    """Clause accuracy by position and teacher agreement; ``feed``: "true" or "own" previous clause."""
    hits = {"first": [], "middle": [], "last": []}
    agree = []
    for i, r in enumerate(samples.rollouts):
        steps = samples.rollout_steps([i])
        if not steps:
            continue
        spans = subs[r["instructions"][0]]
        span_t = torch.as_tensor(spans[:, :2].astype(np.int64))
        cur = [current_sub_instruction(spans[:, 2], r["progress_m"][samples.index[k][1]]) for k in steps]
        pointed_prev = None
        for row, k in enumerate(steps):  # step by step, so "own" can feed the previous estimate
            x, label = samples.batch([k])
            if row == 0:
                prev = torch.full((1, 2), -1)
            elif feed == "true":
                prev = span_t[cur[row - 1]][None]
            else:
                prev = span_t[pointed_prev][None]
            logits, pointer_logits = forward(model, carry, x, prev)
            pointed_prev = int(clause_mass(torch.softmax(pointer_logits, -1)[0].numpy(), spans).argmax())
            where = "first" if cur[row] == 0 else "last" if cur[row] == len(spans) - 1 else "middle"
            hits[where].append(pointed_prev == cur[row])
            agree.append(int(logits.argmax(-1)) == int(label))
    parts = ", ".join(f"{k} {100 * np.mean(v):.1f} %" for k, v in hits.items() if v)
    return f"clause {parts}; teacher agreement {100 * np.mean(agree):.1f} %"


def main():
    seed, epochs = int(sys.argv[1]), int(sys.argv[2])
    paths = RunPaths(PROFILE)
    train_samples, _ = stage_a_samples(paths, "R2R_CE", paraphrases=20, sub_instructions=True, progress=False)
    val, subs = generated_val(paths)
    for variant in sys.argv[3:] or ("plain", "carry"):
        t0 = time.time()
        model, carry = train(seed, epochs, variant, train_samples)
        print(f"{variant}, seed {seed}, {epochs} epochs ({time.time() - t0:.0f} s)", flush=True)
        for feed in (("true", "own") if carry is not None else ("true",)):
            label = f"fed the {feed} previous clause" if carry is not None else "no previous clause"
            print(f"  val_seen, {label}: {score(model, carry, val, subs, feed)}", flush=True)


if __name__ == "__main__":
    main()
