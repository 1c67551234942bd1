"""Can the words alone place the goal? A small text model regresses the goal in the start frame.

    python experiments/words_to_goal.py [EPOCHS]

An instruction describes the route from the start, so where the goal lies as seen from the start
pose (x along the start heading, y to its left; ``dgnav.agent.graph_inputs.to_agent_frame``) is a
function of the words and the house. A small transformer over the frozen MiniLM word features the
planner reads (its embedding layer) is trained on the quick train paths' instructions and their
20 generated paraphrases each, then tested on the benchmark's own val_seen and val_unseen
instructions. Reported: the mean Euclidean error (m) against the best constant guess (the train
targets' mean). Run from the folder holding runs/.
"""
import sys

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from dgnav.agent.graph_inputs import to_agent_frame
from dgnav.data.augment import generated_paraphrases
from dgnav.data.store import Benchmark
from dgnav.run_paths import RunPaths
from dgnav.train.run_models import words_lookup


class WordsToGoal(nn.Module):
    def __init__(self, text_dim: int = 384, hidden: int = 128, layers: int = 2):
        super().__init__()
        self.proj = nn.Sequential(nn.Linear(text_dim, hidden), nn.LayerNorm(hidden))
        block = nn.TransformerEncoderLayer(hidden, 4, 4 * hidden, 0.1, batch_first=True, norm_first=True)
        self.text = nn.TransformerEncoder(block, layers, enable_nested_tensor=False)
        self.head = nn.Sequential(nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, 2))

    def forward(self, words, valid):  # (B, L, 384), (B, L) -> (B, 2) metres
        h = self.text(self.proj(words), src_key_padding_mask=~valid)
        pooled = (h * valid[..., None]).sum(1) / valid.sum(1, keepdim=True)
        return self.head(pooled) * 10.0


def pad(features):
    length = max(len(f) for f in features)
    words = torch.zeros(len(features), length, features[0].shape[1])
    valid = torch.zeros(len(features), length, dtype=torch.bool)
    for i, f in enumerate(features):
        words[i, :len(f)], valid[i, :len(f)] = torch.from_numpy(f), True
    return words, valid


def dataset(bench, split, lookup, paraphrases: int = 0):
    episodes = bench.episodes("R2R_CE", split)
    texts, goals = [], []
    for e in episodes:
        texts.append(e.instruction.instruction_text)
        goals.append(to_agent_frame(e.start_xy, e.start_heading_rad, e.goal_xy))
    if paraphrases:  # per path (its first episode), as Stage A draws them
        firsts = list({e.trajectory_id: e for e in reversed(episodes)}.values())
        by_id = {str(e.episode_id): e for e in firsts}
        for eid, gs in generated_paraphrases(bench, "R2R_CE", firsts, paraphrases, 0).items():
            e = by_id[eid]
            for g in gs:
                texts.append(g.text)
                goals.append(to_agent_frame(e.start_xy, e.start_heading_rad, e.goal_xy))
    return lookup(texts), torch.tensor(np.array(goals))


def errors(model, features, goals, batch_size: int = 256):
    model.eval()
    with torch.inference_mode():
        out = torch.cat([model(*pad(features[i:i + batch_size])) for i in range(0, len(features), batch_size)])
    return (out - goals).norm(dim=-1)


def main():
    epochs = int(sys.argv[1]) if len(sys.argv) > 1 else 8
    torch.manual_seed(0)
    paths = RunPaths("quick")
    bench = Benchmark(paths.benchmark)
    lookup = words_lookup(paths, 0)
    train_x, train_y = dataset(bench, "train", lookup, paraphrases=20)
    tests = {split: dataset(bench, split, lookup) for split in ("val_seen", "val_unseen")}
    mean = train_y.mean(0)
    print(f"{len(train_x)} train instructions; mean goal {mean.tolist()} m from the start")
    model = WordsToGoal()
    opt = torch.optim.AdamW(model.parameters(), lr=1e-3, weight_decay=0.01)
    rng = np.random.default_rng(0)
    for epoch in range(epochs):
        model.train()
        for idx in np.array_split(rng.permutation(len(train_x)), len(train_x) // 64):
            loss = F.smooth_l1_loss(model(*pad([train_x[i] for i in idx])), train_y[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
        row = [f"train {errors(model, train_x[:2000], train_y[:2000]).mean():.2f}"]
        row += [f"{s} {errors(model, x, y).mean():.2f} (constant {(y - mean).norm(dim=-1).mean():.2f})"
                for s, (x, y) in tests.items()]
        print(f"epoch {epoch + 1}: error m: " + ", ".join(row))


if __name__ == "__main__":
    main()
