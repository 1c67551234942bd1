"""Train a planner from scratch on Stage A's train rollouts plus extra rollout shards.

    python experiments/train_agg.py CONFIG.yaml EXTRA_DIR [EXTRA_DIR ...] [--seed K]

The extra shards (e.g. from ``experiments/onpolicy_mix.py``) are appended to the train split as
Stage A loads it; everything else is ``dgnav.stages.train_run``. The planner folder is the
config's name, so give the config a name of its own.
"""
import sys
from pathlib import Path

import dgnav.train.offline as offline
from dgnav.stages import train_run


def main():
    args, seed = sys.argv[1:], None
    if "--seed" in args:
        i = args.index("--seed")
        seed, args = int(args[i + 1]), args[:i] + args[i + 2:]
    config, extra = args[0], [Path(a) for a in args[1:]]
    load = offline.load_rollouts

    def load_with_extra(paths):
        paths = list(paths)
        out = load(paths)
        if paths and Path(paths[0]).parent.name == "train":
            for folder in extra:
                more = load(sorted(folder.glob("shard_*.pt")))
                print(f"+ {len(more)} rollouts from {folder}", flush=True)
                out += more
        return out

    offline.load_rollouts = load_with_extra  # stage_a_samples looks it up at call time
    print(train_run("quick", config, workers=2, progress=True, seed=seed), flush=True)


if __name__ == "__main__":
    main()
