"""Do the planner's position features hold it back? Offline checks of the planner issue's leads 2, 4 and 5.

    python experiments/feature_probe.py memorize [--lr LR] [--per-update K] VARIANT...
    python experiments/feature_probe.py train SEED EPOCHS VARIANT...

Variants rewrite every recorded step's position features (``dgnav.agent.graph_inputs.step_record``)
before batching, nothing else:

* ``base``: as recorded.
* ``no_abs``: the tokens at the agent's own place (the current node, distance < 5 cm) get bearing
  features (0, 0). Recorded, they are sin / cos of atan2(0, 0) - heading = -heading: the absolute
  world heading, a cue to memorise the place by (lead 5).
* ``metres``: the Euclidean and path distances divided by 3 m instead of 30 m, so the 0.5-3 m that
  separate ghosts are 0.17-1 rather than 0.017-0.1 (lead 2).
* ``both``: ``no_abs`` and ``metres``.
* ``metres_mlp``: ``metres``, and the planner embeds the position features with a two-layer MLP
  (7 -> hidden -> hidden, GELU) instead of one linear map: can a richer embedding of where a token
  lies tell apart the ghosts that share a view?
* ``fourier``: no records rewritten; the planner embeds Fourier features of the position instead:
  sin / cos of k x bearing (k = 1..4) and, for the Euclidean and the path distance in metres, d / 3,
  log(1 + d) and sin / cos of 2 pi d / lambda (lambda = 1, 2, 4, 8 m), then one linear map.
* ``no_view_angle``: no records rewritten; the panorama encoder's view-angle features are zeroed
  instead. A view's angle is its offset from the heading at the pose that saw it, so an old
  ghost's token carries an old heading that contradicts its current-frame bearing (lead 4); without
  them a token's direction comes from its bearing features alone.

``memorize`` trains a fresh planner of the notebooks' size (configs/dgnav_reading.yaml's:
hidden 128, 2 graph layers, 1 text and 1 panorama layer) on the first 64 Stage A train rollouts
(their first instruction), K rollouts an update (default 4: 16 updates a pass), and prints its
agreement with the teacher on those very steps after 1, 2, 3, 5, 10 and 25 passes (the issue's
target: 90 % within 5), at AdamW's learning rate LR (default 3e-4; the omegas' is ten times it).

``train`` trains that planner for EPOCHS passes over all Stage A train rollouts (each rollout one of
its path's instructions per epoch, drawn by seed), then prints its agreement with the teacher on
the val_seen rollouts and on one teacher rollout per val_unseen path (recorded once, as
``experiments/unseen_agreement.py`` does): all steps, the first decision, later ones, and moves
back to an earlier ghost; true and shuffled words. Run from the folder holding runs/ (profile:
$DGNAV_PROFILE, default quick).
"""
import os
import sys
import time
from dataclasses import replace

import numpy as np
import torch
import torch.nn.functional as F

from dgnav.eval.agreement import teacher_agreement, with_shuffled_words
from dgnav.model.policy import DGNavPlanner, PlannerConfig
from dgnav.run_paths import RunPaths
from dgnav.train.offline import collect_rollouts, load_rollouts, one_per_instruction
from dgnav.train.run_models import words_lookup
from dgnav.train.stage_a_data import stage_a_configs, stage_a_samples
from dgnav.train.step_samples import StepSamples

PROFILE = os.environ.get("DGNAV_PROFILE", "quick")
SMALL = dict(hidden=128, graph_layers=2, text_layers=1, pano_layers=1)
DIST_FEATURES = (4, 5)  # Euclidean distance / 30, path distance / 30


class FourierPositions(torch.nn.Module):
    """The ``fourier`` variant's position embedding: (..., 7) recorded features -> (..., hidden)."""

    WAVELENGTHS_M = (1.0, 2.0, 4.0, 8.0)

    def __init__(self, hidden: int):
        super().__init__()
        self.proj = torch.nn.Linear(8 + 2 * (2 + 2 * len(self.WAVELENGTHS_M)) + 3, hidden)

    def forward(self, pos: torch.Tensor) -> torch.Tensor:
        theta = torch.atan2(pos[..., 0], pos[..., 1])  # bearing (recorded as sin, cos)
        k = torch.arange(1, 5, dtype=pos.dtype)
        parts = [torch.sin(theta[..., None] * k), torch.cos(theta[..., None] * k)]
        lam = torch.tensor(self.WAVELENGTHS_M, dtype=pos.dtype)
        for f in DIST_FEATURES:
            d = pos[..., f:f + 1] * 30.0  # metres
            parts += [d / 3.0, torch.log1p(d), torch.sin(2 * torch.pi * d / lam), torch.cos(2 * torch.pi * d / lam)]
        parts.append(pos[..., [2, 3, 6]])  # the other recorded features as they are
        return self.proj(torch.cat(parts, -1))


def rewrite(samples: StepSamples, variant: str) -> StepSamples:
    """``samples`` with every record's position features rewritten by ``variant`` (a copy of the records)."""
    if variant in ("base", "no_view_angle", "fourier"):
        return samples
    if variant == "metres_mlp":
        variant = "metres"
    rollouts = []
    for r in samples.rollouts:
        records = []
        for rec in r["records"]:
            pos = rec.pos_features.copy()
            if variant in ("no_abs", "both"):
                here = pos[:, 4] * 30.0 < 0.05
                here[0] = False  # STOP's features stay zero
                pos[here, 0:2] = 0.0
            if variant in ("metres", "both"):
                pos[:, DIST_FEATURES] *= 10.0
            records.append(replace(rec, pos_features=pos))
        rollouts.append({**r, "records": records})
    out = StepSamples.__new__(StepSamples)
    out.__dict__.update(samples.__dict__)
    out.rollouts = rollouts
    return out


def planner(seed: int, variant: str) -> DGNavPlanner:
    torch.manual_seed(seed)
    model = DGNavPlanner(PlannerConfig.preset("dgnav", **SMALL))
    if variant == "no_view_angle":
        model.panorama.angle_features.zero_()
    hidden = model.config.hidden
    if variant == "metres_mlp":
        model.pos_proj = torch.nn.Sequential(torch.nn.Linear(7, hidden), torch.nn.GELU(),
                                             torch.nn.Linear(hidden, hidden))
    if variant == "fourier":
        model.pos_proj = FourierPositions(hidden)
    return model


def update(model, opt, samples: StepSamples, rollout_ids) -> float:
    inputs, labels = samples.rollout_batch(rollout_ids)
    loss = F.cross_entropy(model(inputs)["logits"], labels)
    opt.zero_grad()
    loss.backward()
    torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
    opt.step()
    return loss.item()


def batches(samples: StepSamples, seed: int, epochs: int, rng, per_update: int = 4):
    """Per epoch, the instructions drawn (``seed``, epoch), then the steps of ``per_update`` rollouts at a
    time, in an order drawn from ``rng``."""
    n = len(samples.rollouts)
    for epoch in range(epochs):
        samples.draw_instructions(seed, epoch)
        order = rng.permutation(n)
        for k in range(0, n, per_update):
            yield samples.rollout_steps(order[k:k + per_update])


def optimizer(model, lr: float = 3e-4):
    return torch.optim.AdamW(model.param_groups(lr, 10 * lr), weight_decay=0.01)


def memorize(variants, lr: float = 3e-4, per_update: int = 4):
    train, _ = stage_a_samples(RunPaths(PROFILE), "R2R_CE", progress=False)
    n, checkpoints = min(64, len(train.rollouts)), (1, 2, 3, 5, 10, 25)
    for variant in variants:
        s = rewrite(train, variant)
        seen = restrict(s, n)
        model, rng, t0 = planner(0, variant), np.random.default_rng(0), time.time()
        opt, row = optimizer(model, lr), []
        for p in range(1, max(checkpoints) + 1):
            order = rng.permutation(n)
            for k in range(0, n, per_update):
                update(model, opt, s, order[k:k + per_update])
            if p in checkpoints:
                a = teacher_agreement(model, seen)
                row.append(f"pass {p}: {a['all']['agreement']:.1f}")
        print(f"memorize {variant}, lr {lr:g}, {per_update} rollouts an update: {'; '.join(row)} "
              f"({time.time() - t0:.0f} s)", flush=True)


def restrict(samples: StepSamples, n: int) -> StepSamples:
    """The first ``n`` rollouts of ``samples``, with their drawn words."""
    out = StepSamples.__new__(StepSamples)
    out.__dict__.update(samples.__dict__)
    out.rollouts = samples.rollouts[:n]
    out.index = [(i, j) for i, j in samples.index if i < n]
    out.steps_of = samples.steps_of[:n]
    return out


def unseen_samples(paths: RunPaths) -> StepSamples:
    cfg = replace(stage_a_configs(PROFILE)["val_seen"], split="val_unseen")
    shards = collect_rollouts(paths.benchmark, paths.rollouts("R2R_CE", "val_unseen"), paths.predictor,
                              paths.view_encoder, cfg, workers=2, progress=False)
    unseen = one_per_instruction(load_rollouts(shards))
    texts = sorted({t for r in unseen for t in r["instructions"]})
    return StepSamples(unseen, dict(zip(texts, words_lookup(paths, 0)(texts))))


def agreement_row(model, samples: StepSamples) -> str:
    out = []
    for kind, s in (("true", samples), ("shuffled", with_shuffled_words(samples, 0))):
        a = teacher_agreement(model, s)
        later = [a[f"step{k}"] for k in range(1, 6) if f"step{k}" in a]
        later_rate = sum(x["agreement"] * x["steps"] for x in later) / max(sum(x["steps"] for x in later), 1)
        back = a.get("move_earlier", {"agreement": float("nan"), "steps": 0})
        out.append(f"{kind}: all {a['all']['agreement']:.1f}, first {a['step0']['agreement']:.1f}, "
                   f"later {later_rate:.1f}, back {back['agreement']:.1f} ({back['steps']})")
    return " | ".join(out)


def train(seed: int, epochs: int, variants):
    paths = RunPaths(PROFILE)
    base_train, base_val = stage_a_samples(paths, "R2R_CE", progress=False)
    base_unseen = unseen_samples(paths)
    for variant in variants:
        s, val, unseen = (rewrite(x, variant) for x in (base_train, base_val, base_unseen))
        model, rng, t0 = planner(seed, variant), np.random.default_rng(seed), time.time()
        opt, n = optimizer(model), len(s.rollouts)
        for epoch in range(epochs):
            s.draw_instructions(seed, epoch)
            order = rng.permutation(n)
            for k in range(0, n, 4):
                update(model, opt, s, order[k:k + 4])
        print(f"train {variant} seed {seed}, {epochs} epochs ({time.time() - t0:.0f} s)", flush=True)
        print(f"  val_seen   {agreement_row(model, val)}", flush=True)
        print(f"  val_unseen {agreement_row(model, unseen)}", flush=True)


if __name__ == "__main__":
    if sys.argv[1] == "memorize":
        args, options = sys.argv[2:], {"--lr": 3e-4, "--per-update": 4}
        for flag, default in list(options.items()):
            if flag in args:
                k = args.index(flag)
                options[flag] = type(default)(args[k + 1])
                del args[k:k + 2]
        memorize(args or ["base"], options["--lr"], options["--per-update"])
    elif sys.argv[1] == "train":
        train(int(sys.argv[2]), int(sys.argv[3]), sys.argv[4:] or ["base"])
    else:
        sys.exit(__doc__)
