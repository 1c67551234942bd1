"""How much the object tags say about the teacher's ghost, in the train houses and in new ones.

    python experiments/tag_signal.py [TRAIN_SHARDS]

For every recorded step whose teacher label is a ghost, each ghost's tag match
s = sum_k p_k m_k (what its views show, by the view encoder's heads, times which tags the
instruction names: dgnav.model.object_tags) and its "late" match sum_k p_k m_k r_k. Prints how
often the teacher's ghost has the highest match (ties shared), against the chance 1 / ghosts, on
Stage A's train rollouts (the first TRAIN_SHARDS shards, default 3), val_seen, and the val_unseen
teacher rollouts of experiments/unseen_agreement.py (run that first), with true and shuffled words.
Run from the folder holding runs/.
"""
import sys

import numpy as np
import torch

from dgnav.eval.agreement import with_shuffled_words
from dgnav.model.object_tags import ObjectTags
from dgnav.model.planner_inputs import NODE_GHOST
from dgnav.train.offline import load_rollouts, one_per_instruction
from dgnav.train.pipeline import RunPaths, object_tag_sources, words_lookup
from dgnav.train.step_samples import StepSamples


def best_share(scores: torch.Tensor, label: int) -> float:
    """1 / (number of ghosts tied at the top) if the label is among them, else 0."""
    top = scores == scores.max()
    return float(top[label]) / float(top.sum())


@torch.no_grad()
def signal(tags: ObjectTags, samples: StepSamples, batch: int = 256) -> dict:
    shares = {"match": [], "late": [], "chance": []}
    for start in range(0, len(samples), batch):
        x, labels = samples.batch(range(start, min(start + batch, len(samples))))
        m, r = tags.named(x.words, x.word_valid)
        f = tags.features(x.views, x.visited_index, x.ghost_sources, x.ghost_source_valid, m[x.step_group],
                          r[x.step_group])  # (B, N, 3T)
        t = f.shape[-1] // 3
        match, late = f[..., t:2 * t].sum(-1), f[..., 2 * t:].sum(-1)  # (B, N)
        for b in range(len(labels)):
            ghosts = (x.node_type[b] == NODE_GHOST).nonzero().squeeze(1)
            label = int(labels[b])
            if label == 0 or len(ghosts) < 2:  # STOP, or nothing to choose between
                continue
            at = int((ghosts == label).nonzero()[0, 0])
            shares["match"].append(best_share(match[b, ghosts], at))
            shares["late"].append(best_share(late[b, ghosts], at))
            shares["chance"].append(1.0 / len(ghosts))
    return {k: round(100 * float(np.mean(v)), 1) for k, v in shares.items()} | {"steps": len(shares["chance"])}


def main():
    paths = RunPaths("quick")
    n_train = int(sys.argv[1]) if len(sys.argv) > 1 else 3
    folder = paths.rollouts("R2R_CE", "train")
    sets = {"train": load_rollouts(sorted(folder.glob("shard_*.pt"))[:n_train]),
            "val_seen": one_per_instruction(load_rollouts(sorted(paths.rollouts("R2R_CE", "val_seen")
                                                                 .glob("shard_*.pt")))),
            "val_unseen": one_per_instruction(load_rollouts(sorted(paths.rollouts("R2R_CE", "val_unseen")
                                                                   .glob("shard_*.pt"))))}
    texts = sorted({t for rs in sets.values() for r in rs for t in r["instructions"]})
    words = dict(zip(texts, words_lookup(paths, 0)(texts)))
    encoder, names = object_tag_sources(paths, 0)
    tags = ObjectTags(encoder.config.feature_dim, names.shape[1], 8)
    tags.load(encoder, names)
    for split, rollouts in sets.items():
        s = StepSamples(rollouts, words)
        for kind, ss in (("true", s), ("shuffled", with_shuffled_words(s, 0))):
            print(split, kind, signal(tags, ss), flush=True)


if __name__ == "__main__":
    main()
