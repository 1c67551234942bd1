"""Does a progress target teach the planner where to stop? An offline check of the stop lead.

    python experiments/progress_head.py SEED EPOCHS WEIGHT...

The stop oracle doubles the reading recipe's SR, and on teacher routes knowing the distance left to
within 3 m would stop within 3 m of the goal on 94 % of them (docs/findings.md, "A stop oracle
doubles SR"); the planner's own p(STOP) ranks the goal step with AP about 0.5. Here the planner of
``experiments/feature_probe.py`` (the notebooks' size, plain Stage A samples, 4 rollouts an update,
AdamW 3e-4) trains for EPOCHS passes with an auxiliary head on the STOP token's final state that
regresses the geodesic distance still to go, d = min(geodesic(agent, goal), 10 m) / 10 m
(smooth L1, weighted WEIGHT; 0 is the plain planner). It is the same planner and the same draws for
every weight (training seed SEED), so the weights are paired.

Printed for each weight, on one teacher rollout per val_unseen path (as ``experiments/unseen_agreement.py``
records them) and on the val_seen rollouts: teacher agreement; the AP of p(STOP) for the teacher's
STOP steps (it stops within 1.5 m of the goal); the AP of the head's -d; and where two rules
would first stop along each teacher rollout (within 3 m of the goal, farther, or never): the
argmax rule (STOP scores highest) and the head's rule (predicted d at most 3 m). Run from the folder
holding runs/ (profile: $DGNAV_PROFILE, default quick).
"""
import sys
import time

import numpy as np
import torch
import torch.nn.functional as F
from feature_probe import PROFILE, batches, optimizer, planner, unseen_samples  # experiments/ is on the path
from stop_probe import average_precision

from dgnav.data.store import Benchmark
from dgnav.eval.agreement import teacher_agreement
from dgnav.run_paths import RunPaths
from dgnav.train.stage_a_data import stage_a_samples
from dgnav.train.step_samples import StepSamples

CAP_M = 10.0  # distances beyond are clipped: the head only needs to be right near the goal
NEAR_M = 3.0  # the success radius


def distances_left(samples: StepSamples, bench: Benchmark) -> dict[tuple[int, int], float]:
    """(rollout, record) -> geodesic distance (m) from the recorded position to the episode's goal, capped."""
    episodes = {str(e.episode_id): e for split in ("train", "val_seen", "val_unseen")
                for e in bench.episodes("R2R_CE", split)}
    out = {}
    for i, r in enumerate(samples.rollouts):
        e = episodes[r["episode_id"]]
        navmesh = bench.navmesh(e.scene_id)
        for j, rec in enumerate(r["records"]):
            d = navmesh.distance_to_goal(np.asarray(rec.position_xy, float), e.goal_xy)
            out[(i, j)] = min(float(d), CAP_M)
    return out


def targets(samples: StepSamples, left: dict, steps) -> torch.Tensor:
    return torch.tensor([left[samples.index[k]] / CAP_M for k in steps], dtype=torch.float32)


def train(seed: int, epochs: int, weight: float, samples: StepSamples, left: dict):
    model, rng = planner(seed, "base"), np.random.default_rng(seed)
    torch.manual_seed(seed + 1000)
    head = torch.nn.Linear(model.config.hidden, 1)
    opt = optimizer(model)
    opt.add_param_group({"params": head.parameters(), "lr": 3e-4})
    for steps in batches(samples, seed, epochs, rng):
        inputs, labels = samples.batch(steps)
        out = model(inputs)
        loss = F.cross_entropy(out["logits"], labels)
        if weight > 0:
            pred = head(out["tokens"][:, 0]).squeeze(-1)  # (B,)
            loss = loss + weight * F.smooth_l1_loss(pred, targets(samples, left, steps), beta=0.1)
        opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(list(model.parameters()) + list(head.parameters()), 1.0)
        opt.step()
    return model.eval(), head.eval()


@torch.inference_mode()
def scores(model, head, samples: StepSamples, left: dict):
    """Per labelled step, rollout by rollout: p(STOP), the head's d (m), argmax is STOP, teacher STOP,
    true d (m), rollout index."""
    cols = [[] for _ in range(6)]
    for i in range(len(samples.rollouts)):
        steps = samples.rollout_steps([i])
        if not steps:
            continue
        inputs, labels = samples.batch(steps)
        out = model(inputs)
        probs = torch.softmax(out["logits"], -1)
        for c, v in zip(cols, (probs[:, 0], head(out["tokens"][:, 0]).squeeze(-1) * CAP_M,
                               probs.argmax(-1) == 0, labels == 0, targets(samples, left, steps) * CAP_M,
                               torch.full((len(steps),), i))):
            c.append(v.numpy())
    return [np.concatenate(c) for c in cols]


def first_stops(rule: np.ndarray, d: np.ndarray, owner: np.ndarray) -> tuple[float, float, float]:
    """Shares (%) of rollouts whose first step with ``rule`` true lies within NEAR_M of the goal, farther, never."""
    near = far = never = 0
    for r in np.unique(owner):
        hits = np.flatnonzero(rule[owner == r])
        if not len(hits):
            never += 1
        elif d[owner == r][hits[0]] <= NEAR_M:
            near += 1
        else:
            far += 1
    total = max(near + far + never, 1)
    return 100 * near / total, 100 * far / total, 100 * never / total


def report(tag: str, model, head, samples: StepSamples, left: dict, with_head: bool) -> str:
    p_stop, d_hat, argmax_stop, is_stop, d, owner = scores(model, head, samples, left)
    agree = teacher_agreement(model, samples)["all"]["agreement"]
    line = (f"{tag}: agreement {agree:.1f}, STOP AP p(STOP) {average_precision(p_stop, is_stop):.3f}; "
            "argmax rule first stops within 3 m / farther / never {:.1f} / {:.1f} / {:.1f} %".format(
                *first_stops(argmax_stop, d, owner)))
    if with_head:
        err = np.abs(d_hat - d)
        line += (f"; head: STOP AP {average_precision(-d_hat, is_stop):.3f}, |error| {err.mean():.2f} m "
                 f"({err[d <= 5].mean():.2f} m within 5 m of the goal); d <= 3 m rule "
                 "{:.1f} / {:.1f} / {:.1f} %".format(*first_stops(d_hat <= NEAR_M, d, owner)))
    return line


def main():
    seed, epochs, weights = int(sys.argv[1]), int(sys.argv[2]), [float(w) for w in sys.argv[3:]] or [0.0, 1.0]
    paths = RunPaths(PROFILE)
    bench = Benchmark(paths.benchmark)
    train_samples, val = stage_a_samples(paths, "R2R_CE", progress=False)
    unseen = unseen_samples(paths)
    left = {name: distances_left(s, bench) for name, s in (("train", train_samples), ("val_seen", val),
                                                          ("val_unseen", unseen))}
    for weight in weights:
        t0 = time.time()
        model, head = train(seed, epochs, weight, train_samples, left["train"])
        print(f"weight {weight:g}, seed {seed}, {epochs} epochs ({time.time() - t0:.0f} s)", flush=True)
        for name, s in (("val_seen", val), ("val_unseen", unseen)):
            print("  " + report(name, model, head, s, left[name], weight > 0), flush=True)


if __name__ == "__main__":
    main()
