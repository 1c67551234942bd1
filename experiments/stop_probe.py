"""Is "stop here" in a trained planner's state, or only missing from its STOP score?

    python experiments/stop_probe.py NAME...

For each planner, on the recorded teacher rollouts of quick val_seen (fit) and one per val_unseen
path (test; recorded once, as ``experiments/unseen_agreement.py`` does), every step is labelled
STOP or move by the teacher (it stops within 1.5 m of the goal). A logistic probe is fitted on
val_seen to the planner's final states (eval mode, true words) of the STOP token and of the
current node (the visited token at the agent's place), standardised, L2 1e-2. Printed on
val_unseen: the average precision (AP) and ROC AUC of the planner's own p(STOP) and of the
probe's, the share of STOPs each ranks first within its rollout, and the probe with shuffled words
(fitted and tested shuffled); where rules acting on p(STOP) would stop: ``experiments/landmark_stop.py``.
A probe far above p(STOP) says the state knows where to stop and the score does not use it; a
probe near p(STOP) says the inputs do not carry it. Run from the folder holding runs/ (profile:
$DGNAV_PROFILE, default quick).
"""
import sys

import numpy as np
import torch
from feature_probe import PROFILE, unseen_samples  # experiments/ is on the path of a script run from it

from dgnav.eval.agreement import with_shuffled_words
from dgnav.model.edge_fusion import DIST_SCALE_M
from dgnav.model.planner_inputs import HERE_M, NODE_VISITED
from dgnav.model.policy import load_planner
from dgnav.run_paths import RunPaths
from dgnav.train.offline import load_rollouts, one_per_instruction
from dgnav.train.run_models import words_lookup
from dgnav.train.step_samples import StepSamples


@torch.inference_mode()
def states(model, samples: StepSamples, per_batch: int = 16):
    """(features (S, 2D), p(STOP) (S,), is STOP (S,), rollout index (S,)) over every labelled step."""
    feats, p_stop, y, owner = [], [], [], []
    for i in range(0, len(samples.rollouts), per_batch):
        chunk = list(range(i, min(i + per_batch, len(samples.rollouts))))
        x, labels = samples.rollout_batch(chunk)
        out = model(x)
        v = out["tokens"]  # (B, N, D)
        here = (x.node_type == NODE_VISITED) & (x.pos_features[..., 4] * DIST_SCALE_M < HERE_M)  # (B, N)
        has = here.any(1)
        node = torch.where(has[:, None], (v * here[..., None]).sum(1) / here.sum(1, keepdim=True).clamp(min=1), 0.0)
        feats.append(torch.cat([v[:, 0], node], -1).numpy())
        p_stop.append(torch.softmax(out["logits"], -1)[:, 0].numpy())
        y.append((labels == 0).numpy())
        owner += [samples.index[k][0] for r in chunk for k in samples.steps_of[r]]
    return np.concatenate(feats), np.concatenate(p_stop), np.concatenate(y), np.asarray(owner)


def fit_probe(x, y, l2: float = 1e-2, steps: int = 500):
    mu, sd = x.mean(0), x.std(0) + 1e-6
    xt, yt = torch.as_tensor((x - mu) / sd, dtype=torch.float32), torch.as_tensor(y, dtype=torch.float32)
    w = torch.zeros(x.shape[1], requires_grad=True)
    b = torch.zeros((), requires_grad=True)
    opt = torch.optim.LBFGS([w, b], max_iter=steps, line_search_fn="strong_wolfe")
    pos = float(yt.mean())

    def closure():
        opt.zero_grad()
        weight = torch.where(yt > 0, 0.5 / pos, 0.5 / (1 - pos))  # balanced classes
        loss = (weight * torch.nn.functional.binary_cross_entropy_with_logits(xt @ w + b, yt, reduction="none")).mean()
        loss = loss + l2 * (w ** 2).sum()
        loss.backward()
        return loss

    opt.step(closure)
    return lambda z: torch.sigmoid(torch.as_tensor((z - mu) / sd, dtype=torch.float32) @ w + b).detach().numpy()


def average_precision(score, y) -> float:
    order = np.argsort(-score, kind="stable")
    hits = y[order].astype(float)
    precision = np.cumsum(hits) / np.arange(1, len(hits) + 1)
    return float((precision * hits).sum() / max(hits.sum(), 1))


def roc_auc(score, y) -> float:
    ranks = np.argsort(np.argsort(score, kind="stable"), kind="stable") + 1
    pos = y.astype(bool)
    return float((ranks[pos].sum() - pos.sum() * (pos.sum() + 1) / 2) / (pos.sum() * (~pos).sum()))


def first_in_rollout(score, y, owner) -> float:
    """% of rollouts with a STOP whose highest-scoring step is that STOP."""
    hits = total = 0
    for r in np.unique(owner):
        m = owner == r
        if y[m].any():
            total += 1
            hits += bool(y[m][np.argmax(score[m])])
    return 100.0 * hits / max(total, 1)


def row(label, score, y, owner) -> str:
    return (f"{label:<22} AP {average_precision(score, y):.3f}  AUC {roc_auc(score, y):.3f}  "
            f"STOP ranked first in its rollout {first_in_rollout(score, y, owner):.1f} %")


def main():
    paths = RunPaths(PROFILE)
    seen_rollouts = one_per_instruction(load_rollouts(sorted(paths.rollouts("R2R_CE", "val_seen").glob("shard_*.pt"))))
    texts = sorted({t for r in seen_rollouts for t in r["instructions"]})
    seen = StepSamples(seen_rollouts, dict(zip(texts, words_lookup(paths, 0)(texts))))
    unseen = unseen_samples(paths)
    for name in sys.argv[1:]:
        model = load_planner(paths.planner(name))
        print(f"{name}: fit on {len(seen)} val_seen steps, tested on {len(unseen)} val_unseen steps", flush=True)
        for words, (fit, test) in (("true", (seen, unseen)),
                                   ("shuffled", (with_shuffled_words(seen, 0), with_shuffled_words(unseen, 0)))):
            x_fit, _, y_fit, _ = states(model, fit)
            x_test, p_test, y_test, owner = states(model, test)
            probe = fit_probe(x_fit, y_fit)
            if words == "true":
                print("  " + row("p(STOP)", p_test, y_test, owner))
            print("  " + row(f"probe, {words} words", probe(x_test), y_test, owner), flush=True)


if __name__ == "__main__":
    main()
